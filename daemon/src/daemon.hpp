// r2rd as a whole: reads the config, opens (and locks) the state directory, restores or creates the strategy,
// binds the sockets, starts the plant thread and the adaptation worker, and runs the supervisor until asked to
// stop. main() only parses the command line.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "daemon_options.hpp"

namespace r2r::daemon {

// Exit codes (r2rd --help lists them).
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,       // a runtime error (persistence, threads)
  kExitBadConfig = 2,     // config or command line
  kExitStateRefused = 3,  // the state file is corrupt, truncated or foreign
  kExitRealtime = 4,      // real time required and refused
  kExitInUse = 5,         // another r2rd holds the state directory or a socket
};

struct DaemonArgs {
  std::string config_path;
  std::optional<std::string> state_dir, control_socket, driver_socket, log_level;
  std::optional<PlantKind> plant;
  std::optional<Trigger> trigger;
  std::optional<double> rate;
  std::int64_t operations = -1;  // stop after this many operations (-1: run until stopped)
  bool reset_state = false;
  bool foreground = false;
  bool check_only = false;
};

int run_daemon(const DaemonArgs& args);

}  // namespace r2r::daemon
