// r2rd: the run-to-run soft-landing controller daemon (docs/daemon.md).
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "daemon.hpp"

namespace {

std::atomic<bool> g_main_returned{false};

// exit() or quick_exit() called while r2rd runs, not by r2rd's main returning: a strategy plugin (in-process) or
// a library ended the process. Its status (often 0) would tell systemd "stopped as asked"; r2rd exits 1 instead,
// so that Restart= restarts it. _exit() and the exit_group system call run nothing of r2rd's and cannot be caught
// here: the unit restarts on them too (Restart=always, docs/reliability.md).
void exit_not_from_main() {
  if (g_main_returned.load()) return;
  static const char m[] =
      "r2rd: exit() was called inside r2rd (by a strategy plugin or a library), not by r2rd: exit status 1\n";
  (void)!::write(2, m, sizeof m - 1);
  ::_exit(r2r::daemon::kExitFailure);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace r2r::daemon;
  CLI::App app{
      "r2rd: the run-to-run soft-landing relay controller. For each operation it asks the adaptation strategy "
      "of the config (strategy.id: nelder_mead is R2R-IM, r2r_dm is R2R-DM, or any strategy plugin) for "
      "theta_hat, computes the flatness-based voltage profile and predicted current, plays it on "
      "the plant (the built-in simulated relay, or a relay driver process attached over a Unix socket), "
      "compares the sampled current with the prediction, tells the strategy, and persists the record before "
      "acknowledging it. Controlled through a Unix control socket (r2rctl). r2rd never forks: run it under "
      "systemd (Type=notify, systemd/r2rd.service) or in a terminal.",
      "r2rd"};
  app.set_version_flag("--version", R2R_VERSION_STRING);
  DaemonArgs a;
  a.config_path = "/etc/r2r/r2rd.yaml";
  std::string state_dir, socket, driver_socket, plant, trigger, log_level;
  double rate = 0;
  app.add_option("-c,--config", a.config_path,
                 "YAML config (docs/config.md; the daemon section: docs/daemon.md). Unknown keys are errors.")
      ->capture_default_str();
  app.add_option("--state-dir", state_dir,
                 "Directory of the state file and history (overrides daemon.state_dir; default $STATE_DIRECTORY, "
                 "else /var/lib/r2rd)");
  app.add_option("--socket", socket,
                 "Control socket path (overrides daemon.control.socket; default $RUNTIME_DIRECTORY/control.sock, "
                 "else /run/r2rd/control.sock)");
  app.add_option("--driver-socket", driver_socket,
                 "Socket a relay driver attaches to with --plant socket (overrides daemon.driver.socket; default "
                 "driver.sock next to the control socket)");
  app.add_option("--plant", plant, "sim (built-in simulated relay) or socket (relay driver process); overrides "
                                   "daemon.plant")
      ->check(CLI::IsMember({"sim", "socket"}));
  app.add_option("--trigger", trigger, "sim: periodic, manual (only `operate`) or continuous (back to back); "
                                       "overrides daemon.sim.trigger")
      ->check(CLI::IsMember({"periodic", "manual", "continuous"}));
  app.add_option("--rate", rate, "sim, periodic trigger: operations per second (overrides daemon.sim.rate)")
      ->check(CLI::PositiveNumber);
  app.add_option("-n,--operations", a.operations,
                 "Stop (as on SIGTERM, exit 0) once this many operations of this run are durable");
  app.add_flag("--reset-state", a.reset_state,
               "Start from scratch: move an existing state file and history aside (to "
               "STATE_DIR/discarded-<time>/) instead of continuing from them. Needed when the state file is "
               "refused as corrupt, truncated or foreign.");
  app.add_flag("--adopt-history", a.adopt_history,
               "Continue after the last record of the history when the state file is missing or older than it (a "
               "lost state file, or a backup put back): without it r2rd refuses to start rather than overwrite "
               "committed records (exit 3). The history stays as it is; docs/daemon.md, \"Recovery\".");
  app.add_flag("-f,--foreground", a.foreground,
               "Print one line per operation on stdout instead of logging it, with the columns of `r2rctl watch`: "
               "k, kind, J, v_c, NRMSE_z, R_hat, closed (as r2rd read it), truth (the simulator's), flags. r2rd "
               "never forks either way; logs go to stderr.");
  app.add_flag("--check", a.check_only, "Validate the config and exit (0: usable, 2: errors, listed with file:line)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error (overrides daemon.log.level)")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  app.footer(
      "Signals: SIGTERM/SIGINT finish the operation in flight, save and exit 0; SIGHUP reloads the config at the "
      "next operation boundary (a broken config is reported and the running one stays).\n"
      "Exit codes: 0 stopped as asked; 1 runtime failure; 2 bad config or command line; 3 state file refused "
      "(see --reset-state) or older than the history (see --adopt-history); 4 real time required but refused; 5 another r2rd holds the state directory or "
      "socket.\n"
      "Strategy plugins (r2r_strategy_<id>.so) are searched in R2R_PLUGIN_PATH (colon-separated), then (by an "
      "installed r2rd) in the administrator's directory (/usr/local/lib/r2r/plugins unless built with another "
      "R2R_LOCAL_PLUGIN_DIR), then in the installed plugin directory, then next to the binary (../lib/r2r/plugins, "
      "a build tree); the first directory holding the id wins.\n"
      "Several relays on one host: one r2rd each, e.g. the systemd template r2rd@NAME.service (/etc/r2r/NAME.yaml, "
      "sockets in /run/r2rd/NAME; r2rctl --instance NAME).");
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "r2rd: error: %s\nRun with --help for more information.\n", e.what());
    return kExitBadConfig;
  }
  if (!state_dir.empty()) a.state_dir = state_dir;
  if (!socket.empty()) a.control_socket = socket;
  if (!driver_socket.empty()) a.driver_socket = driver_socket;
  if (!log_level.empty()) a.log_level = log_level;
  if (!plant.empty()) a.plant = plant == "sim" ? PlantKind::sim : PlantKind::socket;
  if (!trigger.empty())
    a.trigger = trigger == "periodic" ? Trigger::periodic : trigger == "manual" ? Trigger::manual : Trigger::continuous;
  if (rate > 0) a.rate = rate;
  // The logging registry first: atexit runs its handlers in reverse order, so the handler registered after it
  // ends the process before the registry's destructor could run under the threads still logging.
  (void)spdlog::default_logger();
  std::atexit(exit_not_from_main);
  std::at_quick_exit(exit_not_from_main);
  const int rc = run_daemon(a);
  g_main_returned.store(true);
  return rc;
}
