// Exit codes of r2r-sim and the status value its helpers return (bad input is a value, never an exception).
#pragma once

#include <string>
#include <utility>

namespace r2r::sim {

// The process exit codes, documented in every --help.
enum class ExitCode : int {
  ok = 0,
  internal = 1,    // the simulator refused a profile (a bug, not an input problem)
  bad_input = 2,   // bad flag, unreadable or invalid config
  infeasible = 3,  // θ̂ cannot be inverted (§3): nothing written
  io_error = 4,    // an output file could not be written: nothing left behind
  incomplete = 5,  // devices not recorded yet: montecarlo interrupted (SIGINT/SIGTERM; complete chunks are kept,
                   // --resume continues), or merge given a shard that is not complete (nothing written)
};

struct Status {
  ExitCode code = ExitCode::ok;
  std::string message;  // what went wrong, naming the flag, key or file
  bool ok() const { return code == ExitCode::ok; }
};

inline Status ok_status() { return {}; }
inline Status fail(ExitCode code, std::string message) { return {code, std::move(message)}; }

}  // namespace r2r::sim
