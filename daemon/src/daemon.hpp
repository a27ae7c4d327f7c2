// r2rd as a whole: reads the config, opens (and locks) the state directory, restores or creates the strategy,
// binds the sockets, starts the plant thread and the adaptation worker, and runs the supervisor until asked to
// stop. main() only parses the command line.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <vector>

#include "daemon_options.hpp"
#include "strategy_factory.hpp"

namespace r2r::daemon {

// Exit codes (r2rd --help lists them).
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,       // a runtime error (persistence, threads)
  kExitBadConfig = 2,     // config or command line
  kExitStateRefused = 3,  // the state file is corrupt, truncated or foreign, or older than the history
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
  bool adopt_history = false;  // continue after the history's last record when the state is older or missing
  bool foreground = false;
  bool check_only = false;
};

int run_daemon(const DaemonArgs& args);

// Everything --check checks, which is everything the start checks before it touches the state directory:
// the config file (core and daemon sections in one pass, sorted by line), users and groups, the command
// line's overrides, the strategy plugin of the config and its options. Empty when the start would accept it;
// *strategy is then the config's strategy, created.
std::vector<ConfigError> check_config(const DaemonArgs& args, ConfigLoad* load, DaemonOptions* options,
                                      MadeStrategy* strategy);

}  // namespace r2r::daemon
