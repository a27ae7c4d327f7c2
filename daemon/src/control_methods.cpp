// The methods of the control protocol (docs/daemon.md lists them with their parameters and results).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "allocation_audit.hpp"
#include "r2r/plant/effects.hpp"
#include "r2r/plant/plant_theta.hpp"
#include "frame_io.hpp"
#include "operation_record.hpp"
#include "strategy_factory.hpp"
#include "supervisor.hpp"

namespace r2r::daemon {

using nlohmann::json;

namespace {

// Parameter checks that answer InvalidParameter with what was expected.
class Params {
 public:
  Params(const json& p, std::vector<std::string> allowed) : p_(p) {
    for (const auto& [k, v] : p.items())
      if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
        error_ = "unknown parameter '" + k + "'" +
                 (allowed.empty() ? " (this method takes none)"
                                  : " (allowed: " + fmt::format("{}", fmt::join(allowed, ", ")) + ")");
        return;
      }
  }
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  std::int64_t integer(const char* key, std::int64_t fallback, std::int64_t lo, std::int64_t hi) {
    if (!p_.contains(key) || !error_.empty()) return fallback;
    const json& v = p_[key];
    if (!v.is_number_integer()) {
      error_ = std::string(key) + " must be an integer";
      return fallback;
    }
    const std::int64_t n = v.get<std::int64_t>();
    if (n < lo || n > hi) {
      error_ = std::string(key) + " must be in " + std::to_string(lo) + " .. " + std::to_string(hi) + ", got " +
               std::to_string(n);
      return fallback;
    }
    return n;
  }
  bool boolean(const char* key, bool fallback) {
    if (!p_.contains(key) || !error_.empty()) return fallback;
    if (!p_[key].is_boolean()) {
      error_ = std::string(key) + " must be true or false";
      return fallback;
    }
    return p_[key].get<bool>();
  }
  bool has(const char* key) const { return p_.contains(key); }
  const json& at(const char* key) const { return p_.at(key); }
  void fail(std::string m) {
    if (error_.empty()) error_ = std::move(m);
  }

 private:
  const json& p_;
  std::string error_;
};

}  // namespace

const std::vector<std::string>& control_method_names() {
  static const std::vector<std::string> m{"status", "params", "history", "strategy.select", "pause",
                                          "resume", "operate", "reset",   "save",            "subscribe"};
  return m;
}

const std::vector<std::string>& control_read_only_methods() {
  // subscribe only reads too (events are what status shows, as it happens); it is bounded by
  // daemon.control.max_subscribers instead.
  static const std::vector<std::string> m{"status", "params", "history", "subscribe"};
  return m;
}

json Supervisor::status() const {
  const WorkerStatus w = board_.get();
  const std::int64_t now = proto::monotonic_ns();
  json st;
  st["version"] = R2R_VERSION_STRING;
  st["protocol"] = kControlProtocol;
  st["pid"] = static_cast<std::int64_t>(::getpid());
  st["uptime_s"] = static_cast<double>(now - started_ns_) / 1e9;
  // not_saving: operations go on but are neither durable nor acknowledged (persistence says why).
  st["state"] = stopping_                     ? "stopping"
                : !persistence_error_.empty() ? "not_saving"
                : w.alarm                     ? "alarm"
                : shared_.paused.load()       ? "paused"
                                              : "running";
  json plant = {{"kind", to_string(s_.options.plant)},
                {"errors", shared_.plant_errors.load()},
                {"duplicates", plant_duplicates_},
                {"events_dropped", shared_.plant_events_dropped.load()},
                {"in_flight", shared_.in_flight.load()},
                // Heap allocations of the plant thread after its first operations (0 is the design).
                {"allocations", audited_allocations()},
                {"last_error", last_plant_error_ ? *last_plant_error_ : json(nullptr)}};
  // What the plant is handed: the voltage, or (flux) the feedforward with the flux reference for the driver's loop.
  plant["actuation"] = to_string(s_.config->actuation);
  if (s_.options.plant == PlantKind::sim) {
    plant["trigger"] = to_string(s_.options.trigger);
    plant["rate_hz"] = s_.options.rate;
    const Rho rho = s_.config->device.resolve();
    plant["device"] = {{"kind", s_.config->device.kind == DeviceSpec::Kind::seeded ? "seeded"
                                : s_.config->device.kind == DeviceSpec::Kind::rho ? "rho"
                                                                                   : "nominal"},
                       {"seed", s_.config->device.seed},
                       {"index", s_.config->device.index},
                       {"rho", rho.vector()}};
    // What the simulated relay does beyond the model (§11): "none" or the effects with their magnitudes.
    plant["effects"] = json::parse(effects_json(s_.config->plant));
    plant["effects_text"] = effects_text(s_.config->plant);
  } else {
    plant["connected"] = shared_.driver_connected.load();
    plant["refused"] = shared_.driver_refused.load();  // connections whose peer is not the driver user/group
    plant["socket"] = s_.driver_socket;
    plant["waiting_for_power_up_R_hat"] = w.waiting_for_R_hat;
  }
  st["plant"] = plant;
  st["operations"] = {{"durable", shared_.last_durable.load()},
                      {"this_run", persisted_this_run_},
                      {"next", shared_.next_operation.load()},
                      {"limit", s_.operation_limit >= 0 ? json(s_.operation_limit) : json(nullptr)}};
  st["persistence"] = persistence_status();
  st["history"] = history_status();
  st["paused"] = {{"active", shared_.paused.load()},
                  {"since", paused_since_ > 0 ? json(paused_since_) : json(nullptr)},
                  {"survives_restart", true}};  // in the state file: kept until `resume`
  std::vector<std::string> pending = w.pending;
  for (const auto& [seq, what] : sent_)
    if (seq > w.commands_seen) pending.push_back(what);
  st["strategy"] = {{"id", w.strategy},
                    {"version", w.strategy_version},
                    {"options", w.spec.options_yaml},
                    {"mapping", to_string(w.problem.mapping)},
                    {"pending", pending},
                    {"last_error", w.last_error}};
  st["alarm"] = {{"active", w.alarm},
                 {"reason", w.alarm_reason},
                 {"consecutive_failures", w.consecutive_failures},
                 {"max_consecutive_failures", s_.options.max_consecutive_failures}};
  const AdequacyState& a = w.adequacy;
  st["model_inadequate"] = {{"active", a.inadequate},
                            {"since", a.since},
                            {"ratio", number(a.ratio)},
                            {"J", number(a.J_low)},
                            {"J_noise", number(a.J_noise)},
                            {"factor", w.adequacy_factor},
                            // operations after a start (or a strategy change) before it may be raised
                            {"warmup", s_.config->adequacy.warmup},
                            {"sigma", number(a.sigma)},
                            {"sigma_estimated", a.sigma_estimated},
                            // J still falling by adequacy.converging_factor per window: "not converged yet"
                            {"converging", a.converging},
                            // the estimate before its bounds, the reference it is compared with, the bounds and
                            // the noise warning (docs/daemon.md)
                            {"sigma_estimate", number(a.sigma_estimate)},
                            {"sigma_reference", number(a.sigma_reference)},
                            {"sigma_min", number(s_.config->adequacy.sigma_min)},
                            {"sigma_max", number(s_.config->adequacy.sigma_max)},
                            {"sigma_suspect", a.sigma_suspect},
                            {"sigma_reason", a.sigma_suspect ? json(a.sigma_reason) : json(nullptr)},
                            {"structure", a.inadequate ? json(a.structure.regressor) : json(nullptr)},
                            {"correlation", a.inadequate ? number(a.structure.correlation) : json(nullptr)}};
  // The model the armature is read through (never the strategy's θ̂): until it is trusted, readings are not known.
  const ReadingStatus& rd = w.reading;
  st["reading"] = {{"known", rd.known},
                   {"trusted", rd.trusted},
                   {"residual", rd.known ? number(rd.residual) : json(nullptr)},
                   {"noise", rd.known ? number(rd.noise) : json(nullptr)},
                   {"theta", rd.known ? json{{"5", number(rd.theta5)}, {"6", number(rd.theta6)},
                                             {"8", number(rd.theta8)}}
                                      : json(nullptr)},
                   {"spread", rd.known ? json{{"5", number(rd.spread5)}, {"6", number(rd.spread6)},
                                              {"8", number(rd.spread8)}}
                                       : json(nullptr)},
                   {"drop", rd.known ? number(rd.drop) : json(nullptr)}};
  // The strategy's θ̂ against the held-open identification, which no strategy touches: a θ̂ that explains J
  // with θ5, θ6, θ8 far from what the held-open current shows is compensating with other parameters.
  if (rd.known && w.last_used) {
    const Theta& t = *w.last_used;
    st["reading"]["strategy_ratio"] = {{"5", number(t(5) / rd.theta5)}, {"6", number(t(6) / rd.theta6)},
                                       {"8", number(t(8) / rd.theta8)}};
  }
  // The consistency verdict (docs/strategies.md "Model adequacy"): a verdict of its own, which neither a J at the
  // floor nor extra parameters silence. null where it does not run (adequacy.consistency off, or R2R-DM, whose θ̂
  // is chosen for v_c).
  if (w.consistency_enabled) {
    const ConsistencyState& c = w.consistency;
    st["theta_inconsistent"] = {{"active", c.inconsistent},
                                {"since", c.inconsistent ? json(c.since) : json(nullptr)},
                                {"converged", c.converged},
                                {"compared", c.compared},
                                {"worst", c.worst != 0 ? json(c.worst) : json(nullptr)},
                                {"excess", number(c.excess)},
                                {"deviation", consistency_components(c.deviation)},
                                {"allowed", consistency_components(c.allowed)}};
  } else {
    st["theta_inconsistent"] = nullptr;
  }
  // The measurement chain in the model (docs/model.md): the config's model.chain, and what the driver's hello
  // reported where the config sets nothing.
  st["chain"] = {{"in_use", w.chain},
                 {"sources", w.chain_sources},
                 {"identified", {{"sensor_offset", number(w.sensor_offset)},
                                 {"sensor_offset_uncertainty", number(w.sensor_offset_uncertainty)},
                                 {"samples", w.sensor_offset_samples}}},
                 {"contradiction", w.chain_contradiction.empty() ? json(nullptr) : json(w.chain_contradiction)}};
  st["counters"] = to_json(w.counters);
  // The deadline (docs/daemon.md): how the strategy's turns keep up with daemon.adaptation.budget.
  // A turn still running counts as long as it has run so far: a hung strategy's turn is the longest.
  const double running = w.busy_since_ns > 0 ? static_cast<double>(now - w.busy_since_ns) / 1e9 : -1.0;
  st["adaptation"] = {
      {"budget_s", w.budget_s},
      {"busy_s", running >= 0 ? json(running) : json(nullptr)},
      {"turn_running_s", running >= 0 ? json(running) : json(nullptr)},
      {"answer_with_plant", w.answer_with_plant},
      {"turns", w.turns},
      {"turns_untold", w.turns_untold},
      {"answered", !w.first_answer_pending},
      {"before_first_answer", w.before_first_answer},
      {"last_turn_s", w.last_turn_s},
      {"max_turn_s", std::max(w.max_turn_s, running)},
      {"late", w.counters.late},
      {"late_answers", w.counters.late_answers},
      {"deadline_missed", w.counters.deadline_missed}};
  st["R_hat"] = number(w.R_hat);
  // Each capture's R̂ against what the capture itself shows of R (docs/driver-protocol.md): disputed captures.
  st["R_hat_check"] = {{"tolerance", w.R_hat_tolerance},
                       {"disputed", w.counters.R_hat_disputed},
                       {"disputing", w.R_hat_disputing},
                       {"last", w.R_hat_dispute},
                       // The hello's power-up R̂ against the last capture that could tell: not a verdict (a coil
                       // that warms moves R), but a power-up R̂ measured on an unsettled current shows here.
                       {"power_up", {{"R_hat", number(w.power_up_R_hat)},
                                     {"capture", number(w.R_capture)},
                                     {"off", number(w.power_up_R_hat / w.R_capture - 1.0)}}}};
  st["last"] = s_.recent.empty() ? json(nullptr) : s_.recent.back();
  // Capture → next profile ready, over the records in memory (planned operations only: the others plan nothing).
  std::vector<double> c;
  for (const auto& r : s_.recent)
    if (r.value("kind", std::string()) == "planned" && r["compute_us"].is_number()) c.push_back(r["compute_us"]);
  if (!c.empty()) {
    std::sort(c.begin(), c.end());
    auto q = [&c](double p) { return c[std::min(c.size() - 1, static_cast<std::size_t>(p * static_cast<double>(c.size())))]; };
    st["compute_us"] = {{"p50", q(0.5)}, {"p99", q(0.99)}, {"max", c.back()}, {"n", c.size()}};
  } else {
    st["compute_us"] = nullptr;
  }
  st["realtime"] = {{"requested", s_.realtime.requested},
                    {"memory_locked", s_.realtime.memory_locked},
                    {"sched_fifo", s_.realtime.scheduled},
                    {"priority", s_.realtime.priority},
                    {"message", s_.realtime.message}};
  const double hb_age = static_cast<double>(now - shared_.heartbeat_ns.load()) / 1e9;
  st["watchdog"] = {{"enabled", watchdog_usec_ > 0},
                    {"interval_s", static_cast<double>(watchdog_usec_) / 1e6},
                    {"heartbeat_age_s", hb_age},
                    {"withheld", watchdog_withheld_}};
  st["control"] = {{"socket", s_.control_socket},
                   {"clients", s_.control->clients()},
                   {"events_dropped", s_.control->events_dropped()}};
  st["state_dir"] = s_.state_dir;
  st["config"] = s_.config_path;
  return st;
}

json Supervisor::params() const {
  const WorkerStatus w = board_.get();
  const StrategyProblem& p = w.problem;
  json names = json::array();
  for (const char* n : Theta::names()) names.push_back(n);
  json out = {{"strategy", w.strategy},
              {"mapping", to_string(p.mapping)},
              {"names", names},
              {"adapted", p.adapted_or_default()},
              {"theta_nominal", theta_json(p.theta_nominal)},
              {"R_hat", number(w.R_hat)}};
  out["theta"] = w.last_used ? theta_json(*w.last_used) : json(nullptr);
  out["x"] = w.last_used ? ratios(*w.last_used, p) : json(nullptr);
  out["best"] = w.best ? json{{"theta", theta_json(*w.best)}, {"x", ratios(*w.best, p)}, {"cost", number(w.best_cost)}}
                       : json(nullptr);
  if (s_.options.plant == PlantKind::sim) {
    // The simulator knows the truth: θ = φ(ρ) of the device, and θ̂/θ per adapted component (§9's figure e).
    const Theta truth = plant_theta(s_.config->device.resolve(), s_.config->plant.effects);
    out["theta_true"] = theta_json(truth);
    if (w.last_used) {
      json r = json::array();
      for (int j : p.adapted_or_default())  // θ10 of a plant without eddy loop is 0: no ratio, null
        r.push_back(truth(j) != 0.0 ? number((*w.last_used)(j) / truth(j)) : json(nullptr));
      out["x_true"] = r;
    }
  } else {
    out["theta_true"] = nullptr;
  }
  return out;
}

void Supervisor::m_history(ClientId c, const json& id, const json& p) {
  Params a(p, {"n", "from"});
  // Bounded so that a reply stays a few MB (a record is ~1 KB).
  const std::int64_t n = a.integer("n", 20, 1, 5000);  // without from: at most the history_memory newest
  const std::int64_t from = a.integer("from", 0, 0, INT64_MAX);
  if (!a.ok()) return s_.control->error(c, id, errors::kInvalidParameter, a.error());
  json ops = json::array();
  if (from > 0) {
    // Older than memory: read the segments on disk.
    std::vector<json> read;
    std::string why;
    s_.history->read_range(from, from + n - 1, &read, &why);
    for (auto& r : read) ops.push_back(std::move(r));
  } else {
    const std::size_t count = std::min<std::size_t>(static_cast<std::size_t>(n), s_.recent.size());
    for (std::size_t k = s_.recent.size() - count; k < s_.recent.size(); ++k) ops.push_back(s_.recent[k]);
  }
  s_.control->reply(c, id, {{"operations", ops}, {"durable", shared_.last_durable.load()}});
}

void Supervisor::m_strategy_select(ClientId c, const json& id, const json& p) {
  Params a(p, {"id", "options"});
  if (!a.ok()) return s_.control->error(c, id, errors::kInvalidParameter, a.error());
  if (!a.has("id") || !a.at("id").is_string() || a.at("id").get<std::string>().empty())
    return s_.control->error(c, id, errors::kInvalidParameter, "id (the strategy plugin's id, a string) is required");
  StrategySpec spec = board_.get().spec;
  spec.id = a.at("id").get<std::string>();
  spec.options_yaml.clear();
  if (a.has("options")) {
    const json& o = a.at("options");
    if (o.is_object())
      spec.options_yaml = o.empty() ? "" : o.dump();  // JSON is YAML: the plugin's option reader parses it
    else if (o.is_string())
      spec.options_yaml = o.get<std::string>();
    else
      return s_.control->error(c, id, errors::kInvalidParameter, "options must be an object or a YAML string");
  }
  const std::string problems = spec.validate(s_.config->mapping, s_.config->model);
  if (!problems.empty()) return s_.control->error(c, id, errors::kInvalidParameter, problems);
  MadeStrategy made = make_strategy(*s_.config, spec);
  if (!made.ok()) return s_.control->error(c, id, errors::kPluginError, made.error);
  WorkerCommand cmd;
  cmd.kind = WorkerCommand::Kind::select_strategy;
  cmd.strategy = std::make_shared<std::optional<StrategyInstance>>(std::move(made.instance));
  cmd.spec = spec;
  cmd.fingerprint = made.fingerprint;
  cmd.version = made.version;
  send(std::move(cmd), "strategy " + spec.id);
  spdlog::info("strategy.select {} (options '{}'): at the next operation boundary", spec.id, spec.options_yaml);
  s_.control->reply(c, id, {{"selected", spec.id}, {"version", made.version}, {"options", spec.options_yaml},
                            {"effective", "next operation boundary"}});
}

void Supervisor::m_operate(ClientId c, const json& id, const json& p) {
  Params a(p, {"n", "wait"});
  const std::int64_t n = a.integer("n", 1, 1, 100000);
  const bool wait = a.boolean("wait", true);
  if (!a.ok()) return s_.control->error(c, id, errors::kInvalidParameter, a.error());
  if (s_.options.plant != PlantKind::sim)
    return s_.control->error(c, id, errors::kBadState,
                             "operate drives the built-in simulator; with a driver the relay decides when to switch");
  if (stopping_) return s_.control->error(c, id, errors::kBadState, "the daemon is stopping");
  if (shared_.paused.load()) return s_.control->error(c, id, errors::kBadState, "paused: resume first");
  if (s_.options.trigger != Trigger::manual)
    return s_.control->error(c, id, errors::kBadState,
                             std::string("the simulator is triggered ") + to_string(s_.options.trigger) +
                                 " (daemon.sim.trigger); operate needs trigger: manual");
  // Queued work is bounded like one request: repeated operate calls (wait: false) cannot pile up without end.
  constexpr std::int64_t kMaxQueued = 100000;
  if (const std::int64_t queued = shared_.operate_requests.load(); queued + n > kMaxQueued)
    return s_.control->error(c, id, errors::kBadState,
                             std::to_string(queued) + " operations are already queued; at most " +
                                 std::to_string(kMaxQueued) + " may wait at once");
  shared_.operate_requests.fetch_add(n);
  shared_.wake_executor.signal();
  if (!wait) return s_.control->reply(c, id, {{"queued", n}});
  OperateWait w{c, id, n, n, {}, proto::monotonic_ns() + (30 + n) * 1'000'000'000LL, shared_.plant_errors.load()};
  operate_waits_.push_back(std::move(w));
}

void Supervisor::m_reset(ClientId c, const json& id, const json& p) {
  Params a(p, {"strategy"});
  const bool strategy = a.boolean("strategy", false);
  if (!a.ok()) return s_.control->error(c, id, errors::kInvalidParameter, a.error());
  const WorkerStatus w = board_.get();
  WorkerCommand cmd;
  cmd.kind = WorkerCommand::Kind::reset;
  cmd.reset_strategy = strategy;
  const std::int64_t seq = send(std::move(cmd), strategy ? "strategy reset" : "");
  spdlog::info("reset: alarm cleared{}", strategy ? "; the strategy restarts from theta_nom at the next boundary" : "");
  command_waits_.push_back({c, id, seq, {{"alarm_was_active", w.alarm}, {"strategy_reset", strategy}}});
}

void Supervisor::m_save(ClientId c, const json& id, const json& p) {
  Params a(p, {});
  if (!a.ok()) return s_.control->error(c, id, errors::kInvalidParameter, a.error());
  std::string why;
  if (!s_.state_store->save(s_.committed, &why))
    return s_.control->error(c, id, errors::kBadState, "save failed: " + why);
  s_.control->reply(c, id, {{"saved", s_.state_store->path()}, {"operations", s_.committed.operations}});
}

void Supervisor::m_subscribe(ClientId c, const json& id, const json& p) {
  static const std::set<std::string> kinds{"operation", "plant", "alarm", "strategy", "strategy_error", "config",
                                           "persistence", "model_inadequate"};
  Params a(p, {"events"});
  if (!a.ok()) return s_.control->error(c, id, errors::kInvalidParameter, a.error());
  std::set<std::string> events;
  if (a.has("events")) {
    const json& e = a.at("events");
    if (!e.is_array()) return s_.control->error(c, id, errors::kInvalidParameter, "events must be a list of names");
    for (const auto& n : e) {
      if (!n.is_string() || kinds.count(n.get<std::string>()) == 0) {
        return s_.control->error(c, id, errors::kInvalidParameter,
                                 "unknown event " + n.dump() + " (events: " + fmt::format("{}", fmt::join(kinds, ", ")) +
                                     ")");
      }
      events.insert(n.get<std::string>());
    }
  }
  if (s_.control->subscribed(c)) return s_.control->error(c, id, errors::kBadState, "already subscribed");
  if (s_.control->subscribers() >= static_cast<std::size_t>(s_.options.control_max_subscribers))
    return s_.control->error(c, id, errors::kBadState,
                             "too many subscribers (daemon.control.max_subscribers = " +
                                 std::to_string(s_.options.control_max_subscribers) + ")");
  json names = json::array();
  for (const auto& e : events) names.push_back(e);
  s_.control->reply(c, id, {{"subscribed", events.empty() ? json(kinds) : names}, {"queue", s_.options.control_event_queue}});
  s_.control->subscribe(c, std::move(events));
}

void Supervisor::on_request(ClientId c, const json& id, const std::string& method, const json& params) {
  try {
    if (method == "status" || method == "params") {
      Params a(params, {});
      if (!a.ok()) return s_.control->error(c, id, errors::kInvalidParameter, a.error());
      return s_.control->reply(c, id, method == "status" ? status() : this->params());
    }
    if (method == "history") return m_history(c, id, params);
    if (method == "strategy.select") return m_strategy_select(c, id, params);
    if (method == "pause" || method == "resume") {
      Params a(params, {});
      if (!a.ok()) return s_.control->error(c, id, errors::kInvalidParameter, a.error());
      const bool pause = method == "pause";
      if (shared_.paused.load() == pause)
        return s_.control->error(c, id, errors::kBadState, pause ? "already paused" : "not paused");
      shared_.paused.store(pause);
      shared_.wake_executor.signal();
      paused_since_ = pause ? std::time(nullptr) : 0;
      // Persisted before the reply: a pause outlives a crash or a reboot until someone resumes.
      const bool saved = save_pause();
      spdlog::info("{}{}",
                   pause ? "paused: the best theta so far is served, nothing is told (sim: no operations); it stays "
                           "paused across restarts until resumed"
                         : "resumed",
                   saved ? "" : " (not saved: " + persistence_error_ + "; a restart now would not know)");
      publish("config", {{"paused", pause}, {"saved", saved}});
      return s_.control->reply(c, id, {{"paused", pause}, {"saved", saved}});
    }
    if (method == "operate") return m_operate(c, id, params);
    if (method == "reset") return m_reset(c, id, params);
    if (method == "save") return m_save(c, id, params);
    if (method == "subscribe") return m_subscribe(c, id, params);
    s_.control->error(c, id, errors::kMethodNotFound,
                      "no method '" + method + "' (methods: " + fmt::format("{}", fmt::join(control_method_names(), ", ")) +
                          ")");
  } catch (const std::exception& e) {
    // A bug in a method must not take the daemon down with it: the client gets the reason.
    spdlog::error("control method {} failed: {}", method, e.what());
    s_.control->error(c, id, errors::kInvalidRequest, std::string("internal error: ") + e.what());
  }
}

void Supervisor::on_disconnect(ClientId c) {
  command_waits_.erase(std::remove_if(command_waits_.begin(), command_waits_.end(),
                                      [c](const CommandWait& w) { return w.client == c; }),
                       command_waits_.end());
  operate_waits_.erase(std::remove_if(operate_waits_.begin(), operate_waits_.end(),
                                      [c](const OperateWait& w) { return w.client == c; }),
                       operate_waits_.end());
}

}  // namespace r2r::daemon
