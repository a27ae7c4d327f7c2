#include "daemon.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <algorithm>
#include <filesystem>
#include <memory>
#include <thread>

#include <spdlog/spdlog.h>

#include "adaptation_worker.hpp"
#include "control_server.hpp"
#include "driver_executor.hpp"
#include "history_store.hpp"
#include "logging.hpp"
#include "metrics.hpp"
#include "r2r/plant/simulated_relay.hpp"
#include "realtime.hpp"
#include "sim_executor.hpp"
#include "state_store.hpp"
#include "strategy_factory.hpp"
#include "supervisor.hpp"
#include "unix_socket.hpp"

namespace r2r::daemon {

namespace fs = std::filesystem;

namespace {

void apply(const DaemonArgs& a, DaemonOptions* o) {
  if (a.state_dir) o->state_dir = *a.state_dir;
  if (a.control_socket) o->control_socket = *a.control_socket;
  if (a.driver_socket) o->driver_socket = *a.driver_socket;
  if (a.plant) o->plant = *a.plant;
  if (a.trigger) o->trigger = *a.trigger;
  if (a.rate) o->rate = *a.rate;
  if (a.log_level) o->log_level = *a.log_level;
}

// Moves the state file and the history aside (never deletes: a person may want to look at them).
bool discard_state(const std::string& dir, std::string* note, std::string* why) {
  const auto stamp = std::chrono::duration_cast<std::chrono::seconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
  const fs::path aside = fs::path(dir) / ("discarded-" + std::to_string(stamp));
  std::error_code ec;
  bool moved = false;
  for (const char* name : {"state", "history"}) {
    const fs::path p = fs::path(dir) / name;
    if (!fs::exists(p, ec)) continue;
    fs::create_directories(aside, ec);
    fs::rename(p, aside / name, ec);
    if (ec) return *why = "cannot move " + p.string() + " aside: " + ec.message(), false;
    moved = true;
  }
  *note = moved ? "--reset-state: the previous state and history were moved to " + aside.string()
                : "--reset-state: there was no previous state";
  return true;
}

// r2rd never deletes a record it once made durable: a history with more than one record after the state's
// count (one is what a crash between the history's sync and the state's rename leaves) means the state file
// was lost or an older one put back. The start refuses, changing nothing, unless the operator adopts the
// history: the operation count then continues after its last record, and the history stays as it is.
bool adopt_or_refuse_history(const HistoryStore& history, bool restored, const std::string& state_path, bool adopt,
                             PersistedState* state) {
  std::int64_t stored = 0;
  std::string why;
  if (!history.stored_last(&stored, &why)) {
    spdlog::critical("refusing to start: {}", why);
    return false;
  }
  const std::int64_t committed = state->operations;
  if (stored <= committed + (restored ? 1 : 0)) {
    if (adopt) spdlog::info("--adopt-history: the history (up to operation {}) agrees with the state", stored);
    return true;
  }
  const std::string what = restored ? "the state file " + state_path + " commits only operation " +
                                          std::to_string(committed) + " (an older state file put back?)"
                                    : "there is no state file " + state_path + " (lost or removed?)";
  if (!adopt) {
    spdlog::critical(
        "refusing to start: the history in {} holds operations up to {}, but {}: continuing would overwrite "
        "operations {}..{}. Nothing was changed. To continue after operation {} with the history as it is, start "
        "once with --adopt-history (the strategy continues from {}); or put back the state file of this history; "
        "or start with --reset-state to move both aside (docs/daemon.md, \"Recovery\").",
        history.dir(), stored, what, committed + 1, stored, stored,
        restored ? "the state file's saved state" : "scratch");
    return false;
  }
  spdlog::warn("--adopt-history: the history holds operations up to {}, but {}: operations continue after {} "
               "(the strategy from {}; the counters count from the state's operation {})",
               stored, what, stored, restored ? "the state file's saved state" : "scratch", committed);
  state->operations = stored;
  return true;
}

}  // namespace

std::vector<ConfigError> check_config(const DaemonArgs& args, ConfigLoad* load, DaemonOptions* options,
                                      MadeStrategy* strategy) {
  *load = load_config_file(args.config_path);
  // The core sections and the daemon section in one pass: the daemon section is kept verbatim by the core
  // loader even when other sections have errors, so every error of the file is listed at once.
  std::vector<ConfigError> errors = load->errors;
  DaemonOptionsLoad dload = load_daemon_options(load->config);
  errors.insert(errors.end(), dload.errors.begin(), dload.errors.end());
  std::stable_sort(errors.begin(), errors.end(), [](const ConfigError& a, const ConfigError& b) {
    return a.line != b.line ? a.line < b.line : a.column < b.column;
  });
  if (!errors.empty()) return errors;
  if (load->config.positions.empty()) {
    // An empty file, only comments, or `~`: every default would run, the simulated relay among them.
    errors.push_back({args.config_path, 0, 0, "",
                      "the config file has no settings (it is empty, only comments, or ~); r2rd would run every "
                      "default: write the sections you mean (docs/config.md, configs/r2rd.yaml)"});
    return errors;
  }
  if (const auto at = load->config.positions.find("reading");
      at != load->config.positions.end() && load->config.reading != ReadingSource::identified) {
    // The safety alarm counts the readings: a reading through the strategy's θ̂ latched R2R-DM into the safe
    // profile (docs/strategies.md, "The armature reading").
    errors.push_back({args.config_path, at->second.line, at->second.column, "reading",
                      "r2rd reads the armature only through the identified model (`identified`, its default); "
                      "`profile` is for the experiment tools (r2r-sim)"});
    return errors;
  }
  *options = dload.options;
  apply(args, options);
  if (const std::string p = options->validate(); !p.empty()) {
    // Only the command line's overrides can be out of range here (the file's values were checked above).
    std::size_t start = 0;
    while (start < p.size()) {
      const std::size_t end = p.find('\n', start);
      const std::string line = p.substr(start, end - start);
      start = end == std::string::npos ? p.size() : end + 1;
      const auto colon = line.find(": ");
      errors.push_back({"command line", 0, 0, "daemon." + line.substr(0, colon), line.substr(colon + 2)});
    }
    return errors;
  }
  // The paths as the start would meet them (a command-line override is the command line's error, a value of
  // the file is at its line, a default at none).
  if (const std::string p = options->check_paths(); !p.empty()) {
    std::size_t start = 0;
    while (start < p.size()) {
      const std::size_t end = p.find('\n', start);
      const std::string line = p.substr(start, end - start);
      start = end == std::string::npos ? p.size() : end + 1;
      const auto colon = line.find(": ");
      const std::string key = "daemon." + line.substr(0, colon);
      const bool overridden = (key == "daemon.state_dir" && args.state_dir) ||
                              (key == "daemon.control.socket" && args.control_socket) ||
                              (key == "daemon.driver.socket" && args.driver_socket);
      ConfigError e{overridden ? "command line" : args.config_path, 0, 0, key, line.substr(colon + 2)};
      if (const auto at = dload.positions.find(key); !overridden && at != dload.positions.end())
        e.line = at->second.line, e.column = at->second.column;
      errors.push_back(e);
    }
    return errors;
  }
  // What the start would find next: the strategy plugin (by id) and whether it takes the options.
  *strategy = make_strategy(load->config, load->config.strategy);
  if (!strategy->ok()) {
    const auto& pos = load->config.positions;
    auto at = pos.find(strategy->error_key);
    if (at == pos.end()) at = pos.find("strategy");
    ConfigError e{args.config_path, 0, 0, strategy->error_key, strategy->error};
    if (at != pos.end()) e.line = at->second.line, e.column = at->second.column;
    errors.push_back(e);
  }
  return errors;
}

int run_daemon(const DaemonArgs& args) {
  std::signal(SIGPIPE, SIG_IGN);
  // A file size limit (LimitFSIZE=, ulimit -f) makes a write fail with EFBIG, which is a full disk to r2rd
  // (not_saving), instead of killing it on every start.
  std::signal(SIGXFSZ, SIG_IGN);

  // ---- config --------------------------------------------------------------------------------------------
  // Read with the default signal actions: a SIGTERM or ^C while reading (a config on a hung file system)
  // ends the process, and --check never blocks them.
  ConfigLoad load;
  DaemonOptions options;
  MadeStrategy checked;
  const std::vector<ConfigError> errors = check_config(args, &load, &options, &checked);
  if (!errors.empty()) {
    for (const auto& e : errors) std::fprintf(stderr, "r2rd: %s\n", e.str().c_str());
    return kExitBadConfig;
  }
  auto config = std::make_shared<const Config>(std::move(load.config));
  const std::string state_dir = options.resolved_state_dir();
  const std::string control_path = options.resolved_control_socket();
  const std::string driver_path = options.resolved_driver_socket();
  if (args.check_only) {
    std::printf("%s: ok (plant %s, strategy %s %s from %s, mapping %s, state %s, control %s%s%s)\n",
                args.config_path.c_str(), to_string(options.plant), config->strategy.id.c_str(),
                checked.version.c_str(), checked.file.c_str(), to_string(config->mapping), state_dir.c_str(), control_path.c_str(),
                options.plant == PlantKind::socket ? ", driver " : "",
                options.plant == PlantKind::socket ? driver_path.c_str() : "");
    return kExitOk;
  }
  // From here a SIGTERM during start-up stays pending and stops the daemon cleanly once it runs (every thread
  // inherits the mask; the supervisor reads them from a signalfd).
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  setup_logging(options.log_level);

  // ---- state directory ----------------------------------------------------------------------------------
  std::string why;
  std::error_code ec;
  const bool created = fs::create_directories(state_dir, ec);
  if (created) fs::permissions(state_dir, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec, ec);
  if (ec) {
    spdlog::critical("cannot create the state directory {}: {}", state_dir, ec.message());
    return kExitFailure;
  }
  DirectoryLock lock;
  switch (lock.acquire(state_dir, &why)) {
    case DirectoryLock::Acquire::held: break;
    case DirectoryLock::Acquire::in_use: spdlog::critical("{}", why); return kExitInUse;
    case DirectoryLock::Acquire::failed: spdlog::critical("{}", why); return kExitFailure;
  }
  std::vector<std::string> start_notes;  // what this start moved aside or found missing: logged, and in status
  if (args.reset_state) {
    std::string note;
    if (!discard_state(state_dir, &note, &why)) {
      spdlog::critical("{}", why);
      return kExitFailure;
    }
    spdlog::warn("{}", note);
    start_notes.push_back(note);
  }
  auto store = std::make_unique<StateStore>(state_dir, options.fsync);
  store->guard(&lock);
  PersistedState state;
  const StateStore::Load loaded = store->load(&state, &why);
  if (loaded == StateStore::Load::refused) {
    spdlog::critical("refusing to start: {}. The file is left as it is; start with --reset-state to move it (and "
                     "the history) aside and begin from scratch.",
                     why);
    return kExitStateRefused;
  }
  const bool restored = loaded == StateStore::Load::loaded;
  if (!restored) {
    state = PersistedState{};
    state.R_hat = state.planned_R_hat = state.power_up_R_hat = std::nan("");
  }
  auto history = std::make_unique<HistoryStore>((fs::path(state_dir) / "history").string(),
                                                options.history_segment_operations, options.history_keep_segments,
                                                options.fsync);
  history->guard(&lock);
  if (!adopt_or_refuse_history(*history, restored, store->path(), args.adopt_history, &state))
    return kExitStateRefused;

  // ---- strategy -----------------------------------------------------------------------------------------
  // The strategy that ran continues (even one chosen by strategy.select) unless the config's selection changed
  // since it was chosen: then the config's starts fresh, with counters and history kept.
  StrategySpec spec = config->strategy;
  bool continue_saved = false;
  if (restored) {
    if (same_strategy(state.config_strategy, config->strategy)) {
      spec = state.strategy;
      continue_saved = true;
    } else {
      spdlog::warn("the config's strategy ({}) differs from the one the saved state was started from ({}): {} "
                   "starts fresh; operation counters and history continue",
                   config->strategy.id, state.config_strategy.id, config->strategy.id);
    }
  }
  MadeStrategy made = same_strategy(spec, config->strategy) ? std::move(checked) : make_strategy(*config, spec);
  if (!made.ok()) {
    spdlog::critical("strategy '{}': {}", spec.id, made.error);
    return kExitBadConfig;
  }
  // Which file: a plugin of R2R_PLUGIN_PATH or of the administrator's directory shadows an installed one.
  spdlog::info("strategy {} {} from {}", spec.id, made.version, made.file);
  if (continue_saved && made.fingerprint != state.problem_fingerprint) {
    spdlog::warn("the strategy's problem changed since the state was saved (timeline, mapping, bounds, options or "
                 "stops in the config): {} starts fresh; operation counters and history continue",
                 spec.id);
    continue_saved = false;
  }
  if (continue_saved) {
    const StrategyStatus st = made.instance->load_state(state.strategy_state);
    if (!st.ok()) {
      spdlog::critical("refusing to start: the saved state of strategy {} in {} does not load: {}. Start with "
                       "--reset-state to move it aside and begin from scratch.",
                       spec.id, store->path(), st.message);
      return kExitStateRefused;
    }
    spdlog::info("restored {} after operation {} from {}", spec.id, state.operations, store->path());
    if (state.strategy_untold > 0)
      spdlog::warn("the strategy was still taking operation {}'s measurement (a slow turn) when the last run ended "
                   "without stopping: its saved state is from before, so it asks again what it asked for that "
                   "operation, and the next operation plays and tells it",
                   state.strategy_untold);
  } else {
    std::string bytes;
    if (const StrategyStatus st = made.instance->save_state(&bytes); !st.ok()) {
      spdlog::critical("strategy {} cannot save its state: {}", spec.id, st.message);
      return kExitFailure;
    }
    state.strategy_state = std::move(bytes);
  }
  state.strategy_untold = 0;  // the loaded (or fresh) strategy asks next: nothing is owed to it
  state.strategy = spec;
  state.config_strategy = config->strategy;
  state.problem_fingerprint = made.fingerprint;
  state.strategy_version = made.version;

  // ---- history ------------------------------------------------------------------------------------------
  std::deque<nlohmann::json> recent;
  std::vector<std::string> notes;
  if (!history->open(state.operations, options.history_memory, &recent, &notes, &why)) {
    spdlog::critical("{}", why);
    return kExitFailure;
  }
  for (const auto& n : notes) spdlog::warn("{}", n);
  start_notes.insert(start_notes.end(), notes.begin(), notes.end());

  // ---- plant --------------------------------------------------------------------------------------------
  std::unique_ptr<SimulatedRelay> sim;
  if (options.plant == PlantKind::sim) {
    sim = std::make_unique<SimulatedRelay>(config->device.resolve(), config->timeline, config->pull_in,
                                           config->plant);
    if (!(std::isfinite(state.R_hat) && state.R_hat > 0.0)) {
      state.R_hat = state.planned_R_hat = state.power_up_R_hat = sim->power_up_resistance();
      spdlog::info("power-up R_hat = {:.6g} ohm", state.R_hat);
    }
    if (config->actuation == Actuation::flux)
      spdlog::info("actuation: flux (the simulated driver's flux loop: K_p = {:.6g} 1/s, K_i = {:.6g} 1/s^2)",
                   config->plant.flux_loop.kp, config->plant.flux_loop.ki);
  } else if (config->actuation == Actuation::flux) {
    spdlog::info("actuation: flux (only a driver whose hello says tracks_flux is served)");
  }
  state.daemon_version = R2R_VERSION_STRING;
  if (int error = 0; !store->save(state, &why, &error)) {
    // A full disk (or a file size limit, a read-only remount, a failing device) is not fatal while r2rd runs,
    // and a restart meets the same disk: r2rd starts, and nothing is saved or acknowledged until writes work.
    if (error != ENOSPC && error != EFBIG && error != EDQUOT && error != EROFS && error != EIO) {
      spdlog::critical("cannot write the state file: {}", why);
      return kExitFailure;
    }
    spdlog::error("cannot write the state file: {}; starting anyway: no operation is saved or acknowledged until "
                  "writes succeed (status.persistence says so from the first one)",
                  why);
  }

  // ---- sockets ------------------------------------------------------------------------------------------
  bool in_use = false;
  const int control_fd = listen_unix(control_path, options.control_mode, options.control_group, &in_use, &why);
  if (control_fd < 0) {
    spdlog::critical("control socket: {}", why);
    return in_use ? kExitInUse : kExitFailure;
  }
  int driver_fd = -1;
  if (options.plant == PlantKind::socket) {
    driver_fd = listen_unix(driver_path, 0660, options.control_group, &in_use, &why);
    if (driver_fd < 0) {
      spdlog::critical("driver socket: {}", why);
      ::close(control_fd);
      ::unlink(control_path.c_str());
      return in_use ? kExitInUse : kExitFailure;
    }
  }

  // The Prometheus endpoint: bound now, so that a taken or forbidden address stops the start with its key.
  std::unique_ptr<MetricsServer> metrics;
  if (!options.metrics_listen.empty()) {
    metrics = MetricsServer::start(options.metrics_listen, &why, &in_use);
    if (!metrics) {
      spdlog::critical("daemon.metrics.listen: {}", why);
      ::close(control_fd);
      ::unlink(control_path.c_str());
      if (driver_fd >= 0) {
        ::close(driver_fd);
        ::unlink(driver_path.c_str());
      }
      return in_use ? kExitInUse : kExitFailure;
    }
    spdlog::info("metrics: http://{}/metrics (Prometheus text format)", options.metrics_listen);
  }

  const int signal_fd = ::signalfd(-1, &mask, SFD_NONBLOCK | SFD_CLOEXEC);

  // ---- real time ----------------------------------------------------------------------------------------
  RealtimeReport rt;
  rt.requested = options.realtime;
  rt.priority = options.realtime_priority;
  if (options.realtime) {
    std::string e;
    rt.memory_locked = lock_memory(&e);
    if (!rt.memory_locked) rt.message = e;
  }

  // ---- threads ------------------------------------------------------------------------------------------
  auto shared = std::make_unique<Shared>();
  shared->last_durable.store(state.operations);
  shared->next_operation.store(state.operations + 1);
  shared->operation_limit.store(args.operations);
  shared->heartbeat_ns.store(proto::monotonic_ns());
  // An operator's pause survives restarts: the relay stays paused until someone resumes it.
  shared->paused.store(state.paused);
  if (state.paused)
    spdlog::warn("paused (as saved in {}): no adaptation until `r2rctl resume`", store->path());
  OutputQueue out(256, shared->wake_supervisor);
  CommandQueue commands(shared->wake_worker);
  StatusBoard board;

  WorkerSetup ws;
  ws.config = config;
  ws.options = options;
  ws.state = state;
  ws.spec = spec;
  ws.config_spec = config->strategy;
  ws.strategy = std::move(made);
  auto worker = std::make_unique<AdaptationWorker>(*shared, out, commands, board, std::move(ws));
  worker->start();

  const ExecutorSettings settings = make_executor_settings(*config, options);
  const int samples = config->timeline.samples();
  std::unique_ptr<Executor> executor;
  if (options.plant == PlantKind::sim)
    executor = std::make_unique<SimExecutor>(*shared, settings, samples, std::move(sim));
  else
    executor = std::make_unique<DriverExecutor>(*shared, settings, samples, driver_fd, args.config_path,
                                                make_driver_limits(*config, options));

  std::thread worker_thread([&worker, &options] {
    if (options.realtime) prefault_stack(256 * 1024);
    worker->run();
  });
  std::thread executor_thread([&executor, &options] {
    if (options.realtime) prefault_stack(256 * 1024);
    executor->run();
  });
  if (options.realtime) {
    std::string e;
    // The deadline's path is the plant thread and the worker (which makes the next profile within the
    // budget); the strategy's own thread stays SCHED_OTHER: a plugin's search must not preempt that path, and
    // one that spins at a real-time priority would take a core from the whole system.
    const int worker_priority = std::max(1, options.realtime_priority - 1);
    rt.scheduled = make_fifo(executor_thread.native_handle(), options.realtime_priority, &e) &&
                   make_fifo(worker_thread.native_handle(), worker_priority, &e);
    if (!rt.scheduled) rt.message += (rt.message.empty() ? "" : "; ") + e;
    if (rt.ok()) {
      rt.message = "plant thread SCHED_FIFO priority " + std::to_string(options.realtime_priority) +
                   ", adaptation worker " + std::to_string(worker_priority) + ", memory locked";
      spdlog::info("real time: {}", rt.message);
    } else if (options.realtime_required) {
      spdlog::critical("real time is required (daemon.realtime.required) but the system refused: {}", rt.message);
    } else {
      spdlog::warn("real time requested but refused, running without: {}", rt.message);
    }
  }

  int code = kExitOk;
  if (options.realtime && options.realtime_required && !rt.ok()) {
    shared->stop.store(true);
    shared->wake_executor.signal();
    code = kExitRealtime;
  } else {
    SupervisorSetup ss;
    ss.config_path = args.config_path;
    ss.config = config;
    ss.options = options;
    ss.state_store = std::move(store);
    ss.history = std::move(history);
    ss.recent = std::move(recent);
    ss.start_notes = std::move(start_notes);
    ss.committed = state;
    nlohmann::json greeting = {{"r2rd", R2R_VERSION_STRING},
                               {"protocol", kControlProtocol},
                               {"plant", to_string(options.plant)},
                               {"methods", control_method_names()}};
    ss.control = std::make_unique<ControlServer>(
        control_fd,
        ControlServer::Limits{static_cast<std::size_t>(options.control_max_line), options.control_max_clients,
                              static_cast<std::size_t>(options.control_event_queue), options.control_max_pending,
                              options.control_idle_timeout},
        greeting, ControlServer::Access::of_group(options.control_group));
    ss.signal_fd = signal_fd;
    ss.foreground = args.foreground;
    ss.operation_limit = args.operations;
    ss.realtime = rt;
    ss.control_socket = control_path;
    ss.driver_socket = driver_path;
    ss.state_dir = state_dir;
    ss.apply_overrides = [args](DaemonOptions* o) { apply(args, o); };
    ss.metrics = std::move(metrics);
    Supervisor supervisor(*shared, out, commands, board, std::move(ss));
    code = supervisor.run();
  }
  shared->stop.store(true);
  shared->wake_executor.signal();
  executor_thread.join();
  out.close();
  shared->wake_worker.signal();
  worker_thread.join();
  if (worker->abandoned()) {
    // A plugin call that never returned is still running on the strategy runner's thread, inside the strategy
    // that the worker owns, and signals the worker's wake-up in `shared` when it returns: both are left alive
    // (reachable from here, so no leak checker counts them) while the process exits.
    static struct Abandoned {
      std::unique_ptr<Shared> shared;
      std::unique_ptr<AdaptationWorker> worker;
    }* const abandoned = new Abandoned{std::move(shared), std::move(worker)};
    (void)abandoned;
    spdlog::warn("exiting with a strategy call still running (abandoned)");
  }
  ::unlink(control_path.c_str());
  if (options.plant == PlantKind::socket) ::unlink(driver_path.c_str());
  return code;
}

}  // namespace r2r::daemon
