#include "supervisor.hpp"

#include <poll.h>
#include <sys/signalfd.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "config_diff.hpp"
#include "frame_io.hpp"
#include "logging.hpp"
#include "record_table.hpp"
#include "strategy_factory.hpp"

namespace r2r::daemon {

using nlohmann::json;

namespace {
constexpr std::int64_t kStatusIntervalNs = 1'000'000'000;  // STATUS= at most once a second
constexpr std::int64_t kPersistRetryNs = 1'000'000'000;    // a refused save is tried again after this
constexpr std::int64_t kLateReportIntervalNs = 10'000'000'000;  // late operations: one log line per 10 s at most

// An event's fields as "key value, key value" for a log line (no JSON syntax; nested values flattened).
std::string event_words(const json& d) {
  if (!d.is_object()) return log_safe(d.is_string() ? d.get<std::string>() : d.dump());
  std::string out;
  for (const auto& [k, v] : d.items()) {
    const std::string value = v.is_string()    ? v.get<std::string>()
                              : v.is_null()      ? std::string("-")
                              : v.is_boolean()   ? std::string(v.get<bool>() ? "yes" : "no")
                              : v.is_structured() ? std::string("(") + std::to_string(v.size()) + " values)"
                                                  : v.dump();
    out += (out.empty() ? "" : ", ") + k + " " + value;
  }
  return log_safe(out);
}

std::string number_text(const json& j, const char* fmt) {
  if (!j.is_number()) return "-";
  char b[32];
  std::snprintf(b, sizeof b, fmt, j.get<double>());
  return b;
}
}  // namespace

Supervisor::Supervisor(Shared& shared, OutputQueue& out, CommandQueue& commands, StatusBoard& board,
                       SupervisorSetup setup)
    : shared_(shared), out_(out), commands_(commands), board_(board), s_(std::move(setup)) {
  started_ns_ = proto::monotonic_ns();
  if (shared_.paused.load()) paused_since_ = static_cast<std::time_t>(s_.committed.paused_since);
  if (sd_watchdog_enabled(0, &watchdog_usec_) <= 0) watchdog_usec_ = 0;
  journal_ = stderr_is_journal();
  summary_.since_ns = started_ns_;
  // The summaries count from this start (the counters of the state file are over the directory's life).
  const WorkerStatus w = board_.get();
  summary_.late_at = w.counters.late;
  summary_.strategy_errors_at = w.counters.strategy_errors;
}

Supervisor::~Supervisor() {
  if (s_.signal_fd >= 0) ::close(s_.signal_fd);
}

void Supervisor::publish(const std::string& kind, json data) {
  s_.control->publish(kind, {{"event", kind}, {"data", std::move(data)}});
}

std::int64_t Supervisor::send(WorkerCommand c, std::string what) {
  const std::int64_t seq = commands_.push(std::move(c));
  if (!what.empty()) sent_.emplace_back(seq, std::move(what));
  while (sent_.size() > 64) sent_.pop_front();
  return seq;
}

void Supervisor::check_command_waits() {
  if (command_waits_.empty()) return;
  const std::int64_t seen = board_.get().commands_seen;
  for (auto it = command_waits_.begin(); it != command_waits_.end();) {
    if (it->seq <= seen || shared_.worker_done.load()) {
      s_.control->reply(it->client, it->id, it->result);
      it = command_waits_.erase(it);
    } else {
      ++it;
    }
  }
}

void Supervisor::begin_stop(int exit_code, const std::string& why) {
  if (!stopping_) {
    spdlog::info("stopping: {} (the operation in flight is finished and saved first)", why);
    sd_notify(0, "STOPPING=1");
    exit_code_ = exit_code;
  }
  if (exit_code != 0) exit_code_ = exit_code;
  stopping_ = true;
  shared_.stop.store(true);
  shared_.wake_executor.signal();
  shared_.wake_worker.signal();
}

void Supervisor::on_signal() {
  signalfd_siginfo si{};
  while (::read(s_.signal_fd, &si, sizeof si) == sizeof si) {
    if (si.ssi_signo == SIGHUP) {
      reload();
    } else if (si.ssi_signo == SIGTERM || si.ssi_signo == SIGINT) {
      begin_stop(0, si.ssi_signo == SIGTERM ? "SIGTERM" : "SIGINT");
    }
  }
}

void Supervisor::reload() {
  sd_notify(0, "RELOADING=1");
  auto done = [this](bool ok, const std::string& message) {
    if (ok)
      spdlog::info("reload: {}", message);
    else
      spdlog::error("reload refused, the running config stays: {}", message);
    publish("config", {{"reloaded", ok}, {"message", message}});
    sd_notify(0, "READY=1");
  };
  if (s_.config_path.empty()) return done(false, "no config file to reload (started without --config)");
  ConfigLoad load = load_config_file(s_.config_path);
  if (!load.ok()) return done(false, "\n" + load.message());
  DaemonOptionsLoad dload = load_daemon_options(load.config);
  if (!dload.ok()) {
    std::string m;
    for (const auto& e : dload.errors) m += e.str() + "\n";
    return done(false, "\n" + m);
  }
  // Command-line overrides of the running daemon stay as they are.
  DaemonOptions& no = dload.options;
  if (s_.apply_overrides) s_.apply_overrides(&no);
  const std::vector<std::string> restart = restart_only_changes(*s_.config, s_.options, load.config, no);
  if (!restart.empty()) {
    std::string m;
    for (const auto& r : restart) m += (m.empty() ? "" : "; ") + r;
    return done(false, m);
  }
  auto config = std::make_shared<const Config>(std::move(load.config));
  WorkerCommand c;
  c.kind = WorkerCommand::Kind::reload;
  c.config = config;
  c.options = no;
  // A new strategy (the config's selection changed, or the problem it runs on): created here so that a bad
  // plugin or option refuses the reload now, with the running one untouched.
  const WorkerStatus w = board_.get();
  const bool config_selection_changed = !same_strategy(config->strategy, s_.config->strategy);
  const StrategySpec target = config_selection_changed ? config->strategy : w.spec;
  const std::string fp = problem_fingerprint(daemon_problem(*config, target));
  if (config_selection_changed || fp != problem_fingerprint(w.problem)) {
    MadeStrategy made = make_strategy(*config, target);
    if (!made.ok()) return done(false, "strategy '" + target.id + "': " + made.error);
    c.strategy = std::make_shared<std::optional<StrategyInstance>>(std::move(made.instance));
    c.spec = target;
    c.fingerprint = made.fingerprint;
    c.version = made.version;
  }
  send(std::move(c), "config reload");
  s_.config = config;
  s_.options = no;
  done(true, "applied at the next operation boundary" +
                 std::string(config_selection_changed ? " (new strategy " + target.id + ", fresh state)" : ""));
}

void Supervisor::plant_event(json data) {
  const std::string kind = data.value("kind", std::string("info"));
  // The text may come from the driver (its name, its fault message): never raw on a log line.
  const std::string text = log_safe(data.value("message", std::string()));
  if (kind == "error" || kind == "driver_fault") {
    spdlog::error("{}{}", kind == "error" ? "plant error: " : "driver fault: ", text);
    last_plant_error_ = data;
    (*last_plant_error_)["time"] = std::time(nullptr);
  } else if (kind == "connected" || kind == "disconnected") {
    spdlog::info("{}", text);
  } else if (kind == "R_hat_disputed" || kind == "chain_contradicted") {
    // The driver's R̂ against the capture, the configured chain against the captures: once as they start to
    // disagree.
    spdlog::warn("plant: {}", text);
  } else {
    if (text.find("duplicate") != std::string::npos) ++plant_duplicates_;
    spdlog::info("plant: {}", text);
  }
  publish("plant", std::move(data));
}

void Supervisor::drain_plant_events() {
  PlantEvent e;
  while (shared_.plant_events.pop(&e))
    plant_event({{"kind", to_string(e.kind)}, {"operation", e.operation}, {"message", std::string(e.text.view())}});
}

void Supervisor::progress(const json& r) {
  if (s_.foreground) {
    // The columns of r2rctl watch (daemon/r2rctl/record_table.hpp).
    if (!progress_header_) std::fputs(ctl::render_history_header().c_str(), stdout);
    progress_header_ = true;
    std::fputs(ctl::render_record_row(r).c_str(), stdout);
    std::fflush(stdout);
  } else if (log_each_operation()) {
    spdlog::info("operation {} {}: J={} v_c={} NRMSE_z={} R_hat={}", r["k"].get<std::int64_t>(),
                 r["kind"].get<std::string>(), number_text(r["J"], "%.4e"), number_text(r["v_c"], "%.4g"),
                 number_text(r["nrmse_z"], "%.3e"), number_text(r["R_hat"], "%.3f"));
    return;
  }
  Summary& m = summary_;
  if (m.count == 0) m.first = r["k"].get<std::int64_t>();
  m.last = r["k"].get<std::int64_t>();
  ++m.count;
  const json& closed = r.contains("closed_read") && !r["closed_read"].is_null() ? r["closed_read"] : r["closed"];
  if (closed.is_boolean() && !closed.get<bool>()) ++m.not_closed;
  if (r["J"].is_number()) {
    const double J = r["J"].get<double>();
    m.J_min = m.have_J ? std::min(m.J_min, J) : J;
    m.J_max = m.have_J ? std::max(m.J_max, J) : J;
    m.J_last = J;
    m.have_J = true;
  }
}

void Supervisor::publish_metrics(bool force) {
  if (!s_.metrics) return;
  const std::int64_t now = proto::monotonic_ns();
  if (!force && static_cast<double>(now - last_metrics_ns_) < s_.options.metrics_interval * 1e9) return;
  last_metrics_ns_ = now;
  s_.metrics->publish(metrics_.render(status()));
}

bool Supervisor::log_each_operation() const {
  return s_.options.log_operations == LogOperations::always ||
         (s_.options.log_operations == LogOperations::automatic && !journal_);
}

void Supervisor::log_summary(bool force) {
  const std::int64_t now = proto::monotonic_ns();
  const double interval = s_.options.log_summary_interval;
  if (interval <= 0.0 || log_each_operation()) return;
  if (!force && static_cast<double>(now - summary_.since_ns) < interval * 1e9) return;
  Summary& m = summary_;
  const WorkerStatus w = board_.get();
  const std::int64_t errors = shared_.plant_errors.load();
  const double span = static_cast<double>(now - m.since_ns) / 1e9;
  if (m.count > 0) {
    char J[96] = "J -";
    if (m.have_J) std::snprintf(J, sizeof J, "J last %.3e A^2 s (min %.3e, max %.3e)", m.J_last, m.J_min, m.J_max);
    spdlog::info("operations {}..{} ({} in {:.0f} s): {}; {} not closed; {} late; {} plant errors; {} strategy "
                 "errors; {}",
                 m.first, m.last, m.count, span, J, m.not_closed, w.counters.late - m.late_at, errors - m.errors_at,
                 w.counters.strategy_errors - m.strategy_errors_at,
                 w.alarm ? "ALARM active" : !persistence_error_.empty() ? "NOT SAVING" : "no alarm");
  } else if (force || errors != m.errors_at) {
    spdlog::info("no operations in the last {:.0f} s ({} durable; {} plant errors)", span,
                 shared_.last_durable.load(), errors - m.errors_at);
  }
  m = Summary{};
  m.since_ns = now;
  m.late_at = w.counters.late;
  m.errors_at = errors;
  m.strategy_errors_at = w.counters.strategy_errors;
}

namespace {

// A number of an event's data; NaN when absent or not a number.
double number_or_nan(const json& data, const char* key) {
  const auto it = data.find(key);
  return it != data.end() && it->is_number() ? it->get<double>() : NAN;
}

// The journal's lines for the model-adequacy alarm and the noise warning; false for another event.
bool log_adequacy_event(const std::string& name, const json& data) {
  const std::string op = data.contains("operation") ? data["operation"].dump() : "?";
  if (name == "model_inadequate" && !data.value("active", false))
    spdlog::info("model adequate again after operation {}: J/J_noise = {:.3g}", op, number_or_nan(data, "ratio"));
  else if (name == "model_inadequate" && data.value("structure", std::string()) == "theta")
    spdlog::warn("model inadequate after operation {}: J/J_noise = {:.3g}; the residual correlates with theta "
                 "({:.2f}): a change of theta_hat would still lower J, so the strategy has not converged (or a theta "
                 "its mapping does not adapt is off); until it does, a matching current does not mean a tracking "
                 "armature",
                 op, number_or_nan(data, "ratio"), number_or_nan(data, "correlation"));
  else if (name == "model_inadequate")
    spdlog::warn("model inadequate after operation {}: J/J_noise = {:.3g}; the residual correlates with {} "
                 "({:.2f}): the plant is outside the model class (or the strategy has not converged), a matching "
                 "current no longer means a tracking armature",
                 op, number_or_nan(data, "ratio"), data.value("structure", std::string("?")),
                 number_or_nan(data, "correlation"));
  else if (name == "theta_inconsistent" && !data.value("active", false))
    spdlog::info("theta_hat consistent with the held-open segments again after operation {}", op);
  else if (name == "theta_inconsistent")
    spdlog::warn("theta inconsistent after operation {}: the converged theta_hat{} is {:.2f} times beyond what the "
                 "held-open segments identify (their spread plus adequacy.consistency_tolerance): the strategy "
                 "explains the current with parameters that compensate an effect the model lacks, so a matching "
                 "current does not mean a tracking armature",
                 op, data.contains("worst") ? data["worst"].dump() : "?", number_or_nan(data, "excess"));
  else if (name == "noise_estimate" && data.value("suspect", false))
    spdlog::warn("noise estimate suspect after operation {}: sigma {:.3g} A from the driver's pre-flux samples is {} "
                 "(reference {:.3g} A, bounds {:.3g}..{:.3g} A); J_noise uses it within the bounds, and a raised "
                 "model-inadequate condition is not cleared by a larger sigma",
                 op, number_or_nan(data, "sigma_estimate"), data.value("reason", std::string("?")),
                 number_or_nan(data, "sigma_reference"), number_or_nan(data, "sigma_min"),
                 data.value("sigma_max", json()).is_null() ? INFINITY : number_or_nan(data, "sigma_max"));
  else if (name == "noise_estimate")
    spdlog::info("noise estimate plausible again after operation {}: sigma {:.3g} A", op,
                 number_or_nan(data, "sigma_estimate"));
  else
    return false;
  return true;
}

}  // namespace

void Supervisor::persist(WorkerOutput& o) {
  if (o.kind == WorkerOutput::Kind::event) {
    const std::string name = o.body.value("event", std::string("event"));
    const json& data = o.body["data"];
    if (name == "plant") return plant_event(data);  // the worker's plant errors (an implausible R̂)
    if (name == "alarm" && data.value("active", false))
      spdlog::error("ALARM: {}", log_safe(data.value("reason", std::string())));
    else if (name == "alarm")
      spdlog::info("alarm cleared{}", data.contains("reason") && data["reason"].is_string() &&
                                              !data["reason"].get<std::string>().empty()
                                          ? ": " + log_safe(data["reason"].get<std::string>())
                                          : std::string());
    else if (log_adequacy_event(name, data))
      ;
    else if (name == "strategy_waiting")
      spdlog::warn("{}", data.value("message", std::string()));
    else if (name == "strategy_error")
      spdlog::error("strategy error in {}: {}", log_safe(data.value("call", std::string())),
                    log_safe(data.value("message", std::string())));
    else if (name == "strategy" && data.value("reset", false))
      spdlog::info("strategy {} restarts from theta_nom", log_safe(data.value("to", std::string())));
    else if (name == "strategy")
      spdlog::info("strategy {} runs now (was {}){}", log_safe(data.value("to", std::string())),
                   log_safe(data.value("from", std::string())),
                   data.value("options", std::string()).empty()
                       ? std::string()
                       : ", options " + log_safe(data.value("options", std::string())));
    else if (name == "config")
      spdlog::info("config applied at the operation boundary (strategy {})", log_safe(data.value("strategy", std::string())));
    else
      spdlog::info("{}: {}", name, event_words(data));
    publish(name, data);
    return;
  }
  unsaved_.push_back(std::move(o));
  flush_unsaved();
}

bool Supervisor::write_one(WorkerOutput& o, std::string* why) {
  if (o.kind == WorkerOutput::Kind::record) {
    // Records come in operation order (the plant thread serves ids in order and rejects any capture of another
    // id). One that skips an id can never be saved: rather than wedge every later save behind it, r2rd stops
    // with exit 1 (systemd restarts it, and a driver replays what was not acknowledged).
    if (o.operation > s_.history->last() + 1) {
      *why = "internal error: the record of operation " + std::to_string(o.operation) + " came before operation " +
             std::to_string(s_.history->last() + 1);
      if (!stopping_) {
        spdlog::critical("{}: stopping (exit 1) so that a restart takes over", *why);
        begin_stop(1, "persistence cannot continue");
      }
      return false;
    }
    // History first, then the state commits the operation: after a crash the history holds every committed
    // operation (and perhaps one uncommitted line, cut on the next start). A line already appended by a try
    // whose state save failed is not appended again.
    if (s_.history->last() < o.operation && !s_.history->append(o.operation, o.body, why)) return false;
    o.state.paused = shared_.paused.load();
    o.state.paused_since = paused_since_;
    return s_.state_store->save(o.state, why);
  }
  o.state.operations = s_.committed.operations;  // a state between operations commits nothing new
  o.state.paused = shared_.paused.load();
  o.state.paused_since = paused_since_;
  return s_.state_store->save(o.state, why);
}

bool Supervisor::save_pause() {
  // The state file as it is, with the new pause. Records waiting for the disk get it too when they are
  // written (write_one), so a refusal now is repaired by the next successful save.
  PersistedState st = s_.committed;
  st.paused = shared_.paused.load();
  st.paused_since = paused_since_;
  std::string why;
  if (!unsaved_.empty() || !s_.state_store->save(st, &why)) return false;
  s_.committed = std::move(st);
  return true;
}

bool Supervisor::flush_unsaved() {
  last_persist_try_ns_ = proto::monotonic_ns();
  std::int64_t saved = 0;
  while (!unsaved_.empty()) {
    std::string why;
    if (!write_one(unsaved_.front(), &why)) {
      if (why != persistence_error_) {
        spdlog::error("cannot save to {}: {}; r2rd keeps running on the last saved state ({} operations) and "
                      "retries every second ({} operations waiting, not acknowledged)",
                      s_.state_dir, why, s_.committed.operations,
                      persistence_status()["pending"].get<std::int64_t>());
        if (persistence_error_.empty()) {
          persistence_since_ = std::time(nullptr);
          metrics_.persistence_failure();
        }
        persistence_error_ = why;
        publish("persistence", persistence_status());
        notify_status(true);
      }
      return false;
    }
    WorkerOutput o = std::move(unsaved_.front());
    unsaved_.pop_front();
    if (o.kind == WorkerOutput::Kind::record) {
      committed_record(o);
      ++saved;
    } else {
      s_.committed = std::move(o.state);
    }
  }
  if (!persistence_error_.empty()) {
    spdlog::info("saving works again: {} waiting operations saved, {} durable", saved, s_.committed.operations);
    persistence_error_.clear();
    publish("persistence", persistence_status());
  }
  return true;
}

json Supervisor::persistence_status() const {
  std::int64_t records = 0;
  for (const auto& o : unsaved_) records += o.kind == WorkerOutput::Kind::record ? 1 : 0;
  return {{"ok", persistence_error_.empty()},
          {"error", persistence_error_.empty() ? json(nullptr) : json(persistence_error_)},
          {"since", persistence_error_.empty() ? json(nullptr) : json(persistence_since_)},
          {"pending", records},
          {"state_dir", s_.state_dir}};
}

json Supervisor::history_status() const {
  json quarantined = json::array();
  for (const auto& q : s_.history->quarantined())
    quarantined.push_back({{"file", q.file}, {"kept_as", q.kept_as}, {"what", q.what}, {"intact_records", q.intact}});
  return {{"dir", s_.history->dir()}, {"quarantined", quarantined}, {"notes", s_.start_notes}};
}

void Supervisor::committed_record(WorkerOutput& o) {
  s_.committed = std::move(o.state);
  shared_.last_durable.store(o.operation, std::memory_order_release);
  shared_.acks.push({o.operation});
  shared_.wake_executor.signal();
  s_.recent.push_back(o.body);
  while (static_cast<int>(s_.recent.size()) > s_.options.history_memory) s_.recent.pop_front();
  ++persisted_this_run_;
  metrics_.observe_record(o.body);
  if (o.body["kind"] == "planned" && o.body["compute_us"].is_number() && compute_us_.size() < 1000000) {
    compute_us_.push_back(o.body["compute_us"].get<double>());
    adapt_us_.push_back(o.body["adapt_us"].get<double>());
  }
  progress(o.body);
  if (o.body["kind"] == "late") report_late(o.operation);
  for (auto& w : operate_waits_) {
    if (w.remaining <= 0) continue;
    if (w.first == 0) w.first = o.operation;
    w.last = o.operation;
    w.records.push_back(o.body);
    // The reply carries the newest records only: a burst of 100 000 would be a 100 MB line.
    if (w.records.size() > kOperateRecords) w.records.erase(w.records.begin());
    --w.remaining;
  }
  publish("operation", o.body);
  notify_status(false);
  if (s_.operation_limit >= 0 && persisted_this_run_ >= s_.operation_limit)
    begin_stop(0, std::to_string(persisted_this_run_) + " operations done (--operations)");
}

void Supervisor::report_late(std::int64_t operation) {
  // A late operation is not told to the strategy (it did not play the strategy's ask, whose answer plays a later
  // operation). Said in the log (at most once per interval, with how many since), besides counters.late and the
  // record's kind.
  ++late_unreported_;
  const std::int64_t now = proto::monotonic_ns();
  if (late_reported_ns_ != 0 && now - late_reported_ns_ < kLateReportIntervalNs) return;
  spdlog::warn("operation {} was late: the strategy's answer was not ready when the plant needed the profile "
               "(daemon.adaptation.budget after the previous capture at the earliest), so the best theta so far was "
               "played and not told; the answer plays a later operation ({} late since the last such line, {} in all)",
               operation, late_unreported_, board_.get().counters.late);
  late_reported_ns_ = now;
  late_unreported_ = 0;
}

void Supervisor::drain_worker() {
  for (WorkerOutput& o : out_.take_all()) persist(o);
  check_operate_waits();
}

void Supervisor::check_operate_waits() {
  const std::int64_t now = proto::monotonic_ns();
  for (auto it = operate_waits_.begin(); it != operate_waits_.end();) {
    if (it->remaining <= 0) {
      s_.control->reply(it->client, it->id,
                        {{"count", it->count}, {"first", it->first}, {"last", it->last}, {"operations", it->records}});
      it = operate_waits_.erase(it);
    } else if (now > it->deadline_ns || stopping_) {
      const bool plant_trouble = shared_.plant_errors.load() > it->errors_at_start;
      s_.control->error(it->client, it->id, plant_trouble ? errors::kPlantError : errors::kBadState,
                        stopping_ ? "the daemon is stopping"
                        : !persistence_error_.empty() ? "the operations are not saved: " + persistence_error_
                        : plant_trouble
                            ? "the operations did not complete: " +
                                  (last_plant_error_ ? (*last_plant_error_)["message"].get<std::string>() : "")
                            : "the operations did not complete in time");
      it = operate_waits_.erase(it);
    } else {
      ++it;
    }
  }
}

void Supervisor::watchdog() {
  if (watchdog_usec_ == 0) return;
  const std::int64_t now = proto::monotonic_ns();
  if (now - last_watchdog_ns_ < static_cast<std::int64_t>(watchdog_usec_) * 1000 / 2) return;
  // Liveness of the plant thread, not a count of operations: a relay may switch once an hour.
  const double age = static_cast<double>(now - shared_.heartbeat_ns.load()) / 1e9;
  if (age <= s_.options.heartbeat_timeout || shared_.executor_done.load()) {
    sd_notify(0, "WATCHDOG=1");
    last_watchdog_ns_ = now;
    if (watchdog_withheld_) spdlog::info("plant thread heartbeat fresh again: watchdog resumed");
    watchdog_withheld_ = false;
  } else if (!watchdog_withheld_) {
    spdlog::error("plant thread heartbeat is {:.1f} s old: WATCHDOG=1 withheld (systemd will restart r2rd)", age);
    watchdog_withheld_ = true;
  }
}

void Supervisor::notify_status(bool force) {
  const std::int64_t now = proto::monotonic_ns();
  if (!force && now - last_status_ns_ < kStatusIntervalNs) return;
  last_status_ns_ = now;
  const WorkerStatus w = board_.get();
  std::string st = "STATUS=";
  if (w.alarm)
    st += "ALARM (safe profile) ";
  else if (shared_.paused.load())
    st += "paused ";
  st += "operation " + std::to_string(shared_.last_durable.load()) + ", strategy " + w.strategy;
  if (s_.options.plant == PlantKind::socket) st += shared_.driver_connected.load() ? ", driver attached" : ", waiting for a driver";
  if (!s_.recent.empty()) st += ", J " + number_text(s_.recent.back()["J"], "%.3e");
  if (!persistence_error_.empty()) st += ", NOT SAVING: " + persistence_error_;
  sd_notify(0, st.c_str());
}

int Supervisor::run() {
  publish_metrics(true);
  sd_notify(0, "READY=1");
  notify_status(true);
  spdlog::info("r2rd {} ready: plant {}, strategy {}, {} operations durable, control socket {}", R2R_VERSION_STRING,
               to_string(s_.options.plant), board_.get().strategy, shared_.last_durable.load(), s_.control_socket);
  std::vector<pollfd> fds;
  for (;;) {
    fds.clear();
    fds.push_back({s_.signal_fd, POLLIN, 0});
    fds.push_back({shared_.wake_supervisor.fd(), POLLIN, 0});
    const std::size_t control_first = fds.size();
    s_.control->poll_fds(&fds);
    ::poll(fds.data(), fds.size(), s_.control->has_work() ? 0 : 200);
    if (fds[0].revents & POLLIN) on_signal();
    if (fds[1].revents & POLLIN) shared_.wake_supervisor.drain();
    drain_plant_events();
    drain_worker();
    if (!unsaved_.empty() && proto::monotonic_ns() - last_persist_try_ns_ >= kPersistRetryNs) flush_unsaved();
    s_.control->handle(fds, control_first, *this);
    check_operate_waits();
    check_command_waits();
    watchdog();
    notify_status(false);
    log_summary(false);
    publish_metrics(false);
    if (stopping_ && shared_.executor_done.load() && shared_.worker_done.load()) {
      drain_plant_events();
      drain_worker();
      break;
    }
  }
  out_.close();
  for (WorkerOutput& o : out_.take_all()) persist(o);
  std::string why;
  if (!flush_unsaved()) {
    const std::int64_t records = persistence_status()["pending"].get<std::int64_t>();
    spdlog::error("{} operations could not be saved ({}): the state file keeps operation {} (a driver replays "
                  "what it still holds to the next start)",
                  records, persistence_error_, s_.committed.operations);
    exit_code_ = 1;
  } else if (!s_.state_store->save(s_.committed, &why)) {
    // The file on disk already holds s_.committed (it changes only after a successful save).
    spdlog::warn("final save failed: {} (the state file holds operation {} already)", why, s_.committed.operations);
  }
  check_operate_waits();
  s_.control->close_all();
  log_summary(true);
  publish_metrics(true);
  if (!compute_us_.empty()) {
    auto q = [](std::vector<double>& v, double p) {
      return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
    };
    std::sort(compute_us_.begin(), compute_us_.end());
    std::sort(adapt_us_.begin(), adapt_us_.end());
    spdlog::info("capture -> next profile over {} planned operations: p50 {:.0f} us, p99 {:.0f} us, max {:.0f} us "
                 "(the worker's own computing per operation, some of it after the profile: p50 {:.0f} us, "
                 "p99 {:.0f} us, max {:.0f} us)",
                 compute_us_.size(), q(compute_us_, 0.5), q(compute_us_, 0.99), compute_us_.back(), q(adapt_us_, 0.5),
                 q(adapt_us_, 0.99), adapt_us_.back());
  }
  {
    const WorkerStatus w = board_.get();
    spdlog::info("strategy turns: {} told an operation this run ({} only asked), the longest {:.3f} ms; "
                 "daemon.adaptation.budget {:.3f} ms: {} late answers, {} late operations, {} missed deadlines "
                 "(counted over the state directory's life)",
                 w.turns, w.turns_untold, w.max_turn_s * 1e3, w.budget_s * 1e3, w.counters.late_answers, w.counters.late,
                 w.counters.deadline_missed);
  }
  spdlog::info("stopped after {} operations this run ({} durable in total)", persisted_this_run_,
               shared_.last_durable.load());
  return exit_code_;
}

}  // namespace r2r::daemon
