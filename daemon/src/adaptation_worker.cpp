#include "adaptation_worker.hpp"

#include <poll.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "config_diff.hpp"
#include "driver_protocol.hpp"
#include "frame_io.hpp"
#include "operation_record.hpp"
#include "r2r/adapt/cost.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r::daemon {

using nlohmann::json;

namespace {

constexpr std::size_t kPlanSlots = 16;  // next (1) + best and safe (ring 4 + held 1 each) + spares
// How long the worker waits for an ask before the plant gets a stand-in plan (the best θ̂, not told) instead:
// long enough for any ask of a working strategy, short enough that a burst of operations barely notices.
constexpr double kAskPatience = 0.25;  // s

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

ExecutorSettings executor_settings(const Config& c, const DaemonOptions& o) {
  ExecutorSettings s;
  s.trigger = static_cast<int>(o.trigger);
  s.rate = o.rate;
  s.capture_timeout = o.capture_timeout;
  s.idle_timeout = o.driver_idle_timeout;
  s.heartbeat_interval = o.heartbeat_interval;
  s.pull_in_always = o.pull_in == PullInRequest::always;
  s.pull_in_voltage = c.pull_in.rated_voltage;
  s.pull_in_duration = c.pull_in.driver_pulse;
  s.max_unacked = o.max_unacked;
  // Checked at start and on reload, where a name that does not resolve is a config error; here it would
  // refuse every driver (fail closed).
  std::string why;
  if (!o.resolve_driver_peer(&s.driver_uid, &s.driver_gid, &why)) {
    s.driver_uid = static_cast<uid_t>(-1);
    s.driver_gid = static_cast<gid_t>(-1);
  }
  s.f_s = c.timeline.f_s;
  s.samples = c.timeline.samples();
  return s;
}

}  // namespace

ExecutorSettings make_executor_settings(const Config& c, const DaemonOptions& o) { return executor_settings(c, o); }


AdaptationWorker::AdaptationWorker(Shared& shared, OutputQueue& out, CommandQueue& commands, StatusBoard& board,
                                   WorkerSetup setup)
    : shared_(shared),
      out_(out),
      commands_(commands),
      board_(board),
      config_(std::move(setup.config)),
      options_(std::move(setup.options)),
      strategy_(std::move(setup.strategy.instance)),
      asker_(shared.wake_worker),
      spec_(std::move(setup.spec)),
      config_spec_(std::move(setup.config_spec)),
      fingerprint_(std::move(setup.strategy.fingerprint)),
      version_(std::move(setup.strategy.version)),
      cycle_(std::make_unique<OperationCycle>(config_->timeline, config_->supply)),
      samples_(config_->timeline.samples()),
      R_hat_(setup.state.R_hat),
      planned_R_hat_(setup.state.planned_R_hat),
      power_up_R_hat_(setup.state.power_up_R_hat),
      have_R_hat_(std::isfinite(setup.state.R_hat) && setup.state.R_hat > 0.0),
      state_(std::move(setup.state)) {
  for (std::size_t k = 0; k < kPlanSlots; ++k) {
    plans_.push_back(std::make_unique<PlanSlot>(samples_));
    free_plans_.push_back(plans_.back().get());
  }
  if (!(std::isfinite(planned_R_hat_) && planned_R_hat_ > 0.0)) planned_R_hat_ = R_hat_;
  if (!(std::isfinite(power_up_R_hat_) && power_up_R_hat_ > 0.0)) power_up_R_hat_ = have_R_hat_ ? R_hat_ : std::nan("");
  if (state_.last_used) cycle_->set_last_used(*state_.last_used);
  shared_.safe_mode.store(state_.alarm);
  reset_adequacy();
  cache_best();
}

void AdaptationWorker::reset_adequacy() {
  // The simulator's sensor is configured; a driver's noise is estimated from the pre-flux unless adequacy.sigma
  // says what it is.
  const Config& c = *config_;
  const AdequacyOptions o = options_.plant == PlantKind::sim ? c.adequacy_for_simulator() : c.adequacy;
  adequacy_.emplace(o, c.timeline.f_s, static_cast<int>(std::lround(c.timeline.t_p * c.timeline.f_s)));
}

void AdaptationWorker::observe_adequacy(std::int64_t operation, double J, const Capture& c, const Profile& profile,
                                        double R_hat) {
  const AdequacyState& a = adequacy_->observe(operation, J, c.i, profile.y2_hat, profile.u, R_hat);
  if (!a.raised && !a.cleared) return;
  // Once per transition: the event stream and the journal (the supervisor logs every event once).
  event("model_inadequate", {{"active", a.inadequate},
                             {"operation", operation},
                             {"ratio", number(a.ratio)},
                             {"J", number(a.J_low)},
                             {"J_noise", number(a.J_noise)},
                             {"sigma", number(a.sigma)},
                             {"sigma_estimated", a.sigma_estimated},
                             {"structure", a.structure.regressor},
                             {"correlation", number(a.structure.correlation)}});
}

AdaptationWorker::~AdaptationWorker() {
  ExecutorReconfig* r = nullptr;
  while (shared_.returned_reconfigs.pop(&r)) {
    delete r->plant;
    delete r;
  }
}

Theta AdaptationWorker::normalised(Theta theta, double R_hat) const {
  // As OperationCycle does for asks: the host owns what the strategy does not adapt.
  const StrategyProblem& p = strategy_->problem();
  const std::vector<int> adapted = p.adapted_or_default();
  for (int j = 1; j <= Theta::kSize; ++j)
    if (std::find(adapted.begin(), adapted.end(), j) == adapted.end()) theta(j) = p.theta_nominal(j);
  theta(7) = R_hat;
  return theta;
}

PlanSlot* AdaptationWorker::free_plan() {
  reclaim();
  if (free_plans_.empty()) return nullptr;
  PlanSlot* p = free_plans_.back();
  free_plans_.pop_back();
  return p;
}

void AdaptationWorker::reclaim() {
  PlanSlot* p = nullptr;
  while (shared_.returned_plans.pop(&p)) free_plans_.push_back(p);
  ExecutorReconfig* r = nullptr;
  while (shared_.returned_reconfigs.pop(&r)) {
    delete r->plant;  // the simulated relay the plant thread swapped out
    delete r;
  }
}

void AdaptationWorker::event(const char* name, json data) {
  WorkerOutput o;
  o.kind = WorkerOutput::Kind::event;
  o.body = {{"event", name}, {"data", std::move(data)}};
  out_.push(std::move(o));
}

void AdaptationWorker::plant_error(std::int64_t operation, const std::string& message) {
  shared_.plant_errors.fetch_add(1, std::memory_order_relaxed);
  event("plant", {{"kind", "error"}, {"operation", operation}, {"message", message}});
}

bool AdaptationWorker::plausible_R_hat(double R_hat, std::string* why) const {
  const double f = options_.R_hat_factor;
  char m[240];
  if (!(std::isfinite(R_hat) && R_hat > 0.0)) {
    std::snprintf(m, sizeof m, "R_hat %g ohm is not a resistance", R_hat);
    return *why = m, false;
  }
  if (!std::isfinite(power_up_R_hat_)) return true;  // nothing to compare with yet
  const double lo = power_up_R_hat_ / f, hi = power_up_R_hat_ * f;
  if (R_hat >= lo && R_hat <= hi) return true;
  std::snprintf(m, sizeof m,
                "R_hat %.6g ohm is outside the plausible %.6g .. %.6g ohm (daemon.safety.R_hat_factor %g around the "
                "power-up %.6g ohm): the previous %.6g ohm is kept",
                R_hat, lo, hi, f, power_up_R_hat_, R_hat_);
  return *why = m, false;
}

void AdaptationWorker::raise_alarm(const std::string& reason) {
  state_.alarm = true;
  state_.alarm_reason = reason;
  publish_safe();  // with the current R̂ as θ7 of its records
  shared_.safe_mode.store(true, std::memory_order_release);
  shared_.wake_executor.signal();
  event("alarm", {{"active", true}, {"reason", reason}});
}

void AdaptationWorker::cache_best() {
  Theta best;
  double cost = 0.0;
  const StrategyStatus st = strategy_->best(&best, &cost);
  if (st.ok()) {
    best_ = best;
    best_cost_ = cost;
  } else {
    best_.reset();
    plugin_error("best", st.message, st.code, state_.operations);
  }
}

void AdaptationWorker::plugin_error(const char* call, const std::string& message, json code,
                                    std::int64_t operation) {
  ++state_.counters.strategy_errors;
  last_error_ = {{"name", "PluginError"}, {"strategy", spec_.id}, {"call", call},       {"code", std::move(code)},
                 {"message", message},    {"operation", operation}, {"time", unix_now()}};
  event("strategy_error", last_error_);
}

void AdaptationWorker::plan_next(double R_hat) {
  if (!asker_.busy()) {
    // The ask runs alone: what the worker needs of the strategy meanwhile (best θ̂) is read now. An ask does
    // not change the strategy's state, so this stays right until the next tell.
    cache_best();
    asker_.start(*strategy_);
  }
  const bool answered = asker_.wait(kAskPatience);
  if (!answered && !stand_in_)
    plugin_error("ask", "no answer after " + std::to_string(kAskPatience) +
                            " s: the plant plays the best theta so far (not told) until it answers",
                 nullptr, shared_.next_operation.load());
  publish_next(R_hat, answered);
}

void AdaptationWorker::publish_next(double R_hat, bool answered) {
  PlanSlot* p = free_plan();
  if (p == nullptr) return;  // cannot happen with kPlanSlots; the executor would serve best θ̂ (late)
  p->kind = PlanKind::next;
  PlannedOperation& planned = p->planned;
  const StrategyProblem& problem = strategy_->problem();
  cycle_->begin(shared_.next_operation.load(), &planned);
  bool accepted = false;
  if (answered) {
    const StrategyAsker::Answer a = asker_.take();
    if (a.status.ok()) {
      accepted = cycle_->accept(problem, a.theta, R_hat, &planned);
    } else {
      plugin_error("ask", a.status.message, a.status.code, planned.operation);
      cycle_->reject(problem, "ask failed: " + a.status.message, R_hat, &planned);
    }
  } else {
    char why[160];
    std::snprintf(why, sizeof why, "strategy busy: its ask has not answered for %.2f s (best theta so far, not told)",
                  asker_.running_s());
    cycle_->reject(problem, why, R_hat, &planned);
  }
  if (!accepted) cycle_->fall_back(problem, best_ ? &*best_ : nullptr, R_hat, &planned);
  stand_in_ = !answered;
  p->reason.set(planned.fallback_reason);
  p->crc = proto::profile_crc(planned.profile.u);
  p->planned_ns = proto::monotonic_ns();
  planned_R_hat_ = R_hat;
  ask_outstanding_ = true;
  shared_.next_plans.push(p);
  shared_.wake_executor.signal();
}

void AdaptationWorker::publish_best() {
  PlanSlot* p = free_plan();
  if (p == nullptr) return;
  const StrategyProblem& problem = strategy_->problem();
  const Theta nominal = normalised(problem.theta_nominal, R_hat_);
  std::vector<Theta> candidates;
  if (best_) candidates.push_back(normalised(*best_, R_hat_));
  if (cycle_->last_used().all_finite() && cycle_->last_used()(1) != 0.0)
    candidates.push_back(normalised(cycle_->last_used(), R_hat_));
  candidates.push_back(nominal);
  for (const Theta& c : candidates) {
    if (problem.in_bounds(c) && cycle_->controller().compute(c, &p->planned.profile).ok()) {
      p->kind = PlanKind::best;
      p->planned.asked = p->planned.used = c;
      p->planned.fallback = false;
      p->planned.asked_in_bounds = p->planned.asked_feasible = true;
      p->reason.set("best theta so far (not told to the strategy)");
      p->crc = proto::profile_crc(p->planned.profile.u);
      p->planned_ns = proto::monotonic_ns();
      if (!shared_.best_plans.push(p)) return free_plans_.push_back(p);  // as in publish_safe
      shared_.wake_executor.signal();
      return;
    }
  }
  free_plans_.push_back(p);  // nothing feasible: the executor keeps its previous best
}

void AdaptationWorker::publish_safe() {
  PlanSlot* p = free_plan();
  if (p == nullptr) return;
  // The uncontrolled activation (§2, §5.4): constant rated voltage, no prediction (J is not defined).
  const double u = std::clamp(config_->pull_in.rated_voltage, config_->supply.u_min, config_->supply.u_max);
  Profile& pr = p->planned.profile;
  std::fill(pr.u.begin(), pr.u.end(), u);
  std::fill(pr.u_ff.begin(), pr.u_ff.end(), u);
  std::fill(pr.y1_hat.begin(), pr.y1_hat.end(), std::nan(""));
  std::fill(pr.y2_hat.begin(), pr.y2_hat.end(), std::nan(""));
  pr.clipped = 0;
  const Theta nominal = normalised(strategy_->problem().theta_nominal, R_hat_);
  p->kind = PlanKind::safe;
  p->planned.asked = p->planned.used = nominal;
  p->planned.fallback = false;
  p->planned.asked_in_bounds = p->planned.asked_feasible = true;
  p->reason.set("safe profile: constant rated voltage (alarm raised)");
  p->crc = proto::profile_crc(pr.u);
  // The plant thread takes the newest and gives the older ones back; while it has not collected them (no
  // driver attached) the ring may be full, and the slot goes back to the pool instead of being lost.
  if (!shared_.safe_plans.push(p)) return free_plans_.push_back(p);
  shared_.wake_executor.signal();
}

PersistedState AdaptationWorker::snapshot() const {
  PersistedState s = state_;
  s.R_hat = R_hat_;
  s.planned_R_hat = planned_R_hat_;
  s.power_up_R_hat = power_up_R_hat_;
  s.strategy = spec_;
  s.config_strategy = config_spec_;
  s.problem_fingerprint = fingerprint_;
  s.strategy_version = version_;
  if (cycle_->last_used().all_finite() && cycle_->last_used()(1) != 0.0) s.last_used = cycle_->last_used();
  s.daemon_version = R2R_VERSION_STRING;
  s.saved_at = unix_now();
  return s;
}

void AdaptationWorker::refresh_status() {
  WorkerStatus st;
  st.strategy = spec_.id;
  st.strategy_version = version_;
  st.spec = spec_;
  st.problem = strategy_->problem();
  if (cycle_->last_used().all_finite() && cycle_->last_used()(1) != 0.0) st.last_used = cycle_->last_used();
  if (best_) {
    st.best = normalised(*best_, R_hat_);
    st.best_cost = best_cost_;
  }
  st.last_error = last_error_;
  st.R_hat = R_hat_;
  st.alarm = state_.alarm;
  st.alarm_reason = state_.alarm_reason;
  if (adequacy_) st.adequacy = adequacy_->state(), st.adequacy_factor = adequacy_->options().factor;
  st.consecutive_failures = state_.consecutive_failures;
  st.counters = state_.counters;
  st.processed = state_.operations;
  for (const auto& c : pending_) {
    if (c.kind == WorkerCommand::Kind::select_strategy) st.pending.push_back("strategy " + c.spec.id);
    if (c.kind == WorkerCommand::Kind::reset) st.pending.push_back("strategy reset");
    if (c.kind == WorkerCommand::Kind::reload) st.pending.push_back("config reload");
  }
  st.waiting_for_R_hat = !have_R_hat_;
  st.commands_seen = commands_seen_;
  board_.set(std::move(st));
}

void AdaptationWorker::apply_reload(const WorkerCommand& c) {
  const Config& nc = *c.config;
  const Config& oc = *config_;
  if (c.strategy && c.strategy->has_value()) {
    strategy_.emplace(std::move(**c.strategy));
    c.strategy->reset();
    spec_ = c.spec;
    fingerprint_ = c.fingerprint;
    version_ = c.version;
  }
  config_spec_ = nc.strategy;
  if (!same_timeline(nc.timeline, oc.timeline) || !same_supply(nc.supply, oc.supply)) {
    const Theta last = cycle_->last_used();
    cycle_ = std::make_unique<OperationCycle>(nc.timeline, nc.supply);
    if (last.all_finite() && last(1) != 0.0) cycle_->set_last_used(last);
  }
  auto* r = new ExecutorReconfig;
  r->settings = executor_settings(nc, c.options);
  if (c.options.plant == PlantKind::sim && !same_sim_plant(nc, oc)) {
    r->plant = new SimulatedRelay(nc.device.resolve(), nc.timeline, nc.pull_in, nc.plant);
  }
  if (!shared_.reconfigs.push(r)) {
    delete r->plant;
    delete r;
  }
  shared_.wake_executor.signal();
  config_ = c.config;
  options_ = c.options;
  reset_adequacy();
  publish_safe();
  event("config", {{"reloaded", true}, {"strategy", spec_.id}});
}

void AdaptationWorker::apply_pending() {
  for (WorkerCommand& c : pending_) {
    switch (c.kind) {
      case WorkerCommand::Kind::select_strategy:
        if (c.strategy && c.strategy->has_value()) {
          const std::string old = spec_.id;
          strategy_.emplace(std::move(**c.strategy));
          c.strategy->reset();
          spec_ = c.spec;
          fingerprint_ = c.fingerprint;
          version_ = c.version;
          event("strategy", {{"from", old}, {"to", spec_.id}, {"options", spec_.options_yaml}});
          reset_adequacy();
        }
        break;
      case WorkerCommand::Kind::reset: {
        MadeStrategy made = make_strategy(*config_, spec_);
        if (!made.ok()) {
          plugin_error("reset", made.error, nullptr, state_.operations);
          break;
        }
        strategy_.emplace(std::move(*made.instance));
        fingerprint_ = made.fingerprint;
        version_ = made.version;
        event("strategy", {{"from", spec_.id}, {"to", spec_.id}, {"reset", true}});
        reset_adequacy();
        break;
      }
      case WorkerCommand::Kind::reload:
        apply_reload(c);
        break;
    }
  }
  pending_.clear();
}

void AdaptationWorker::boundary() {
  // While an ask is still running, the strategy cannot be changed or saved: that waits for its answer (the
  // persisted state stays the one from before that ask, which a restart asks again).
  if (!asker_.busy()) {
    apply_pending();
    // The state that is persisted is the strategy's after its last tell and before its next ask: on a restart
    // it is loaded and asked again, which gives the same θ̂ (conformance: save/load round trip).
    std::string bytes;
    const StrategyStatus st = strategy_->save_state(&bytes);
    if (st.ok())
      state_.strategy_state = std::move(bytes);
    else
      plugin_error("save_state", st.message, st.code, state_.operations);
  }
  plan_next(R_hat_);
  publish_best();
}

void AdaptationWorker::start() {
  publish_safe();
  if (have_R_hat_) {
    // The first plan after a restart is the one the previous run had outstanding: same state, same R̂.
    plan_next(planned_R_hat_);
    publish_best();
    started_ = true;
  }
  refresh_status();
}

void AdaptationWorker::process(OpSlot* slot) {
  take_commands();
  const std::int64_t t0 = proto::monotonic_ns();
  const Config& cfg = *config_;
  const Capture& c = slot->capture;
  const bool predicted = slot->kind != PlayedKind::safe && slot->kind != PlayedKind::unknown;
  OperationMetrics m;
  if (slot->has_truth) {
    m = compute_metrics(cfg.timeline, slot->truth_rho, cfg.plant.contact, slot->planned.profile, c, slot->truth);
  } else {
    // A driver: only what the capture carries.
    const Profile& pr = slot->planned.profile;
    m.J = cost_im(c.i.data(), pr.y2_hat.data(), c.i.size(), cfg.timeline.f_s);
    m.v_c = c.impact_measured ? c.v_c : OperationMetrics::kNaN;
    m.v_c_first = c.impact_measured ? c.v_c_first : OperationMetrics::kNaN;
    m.closed_in_window = c.closed_known && c.closed;
    m.failure = c.failure;
    m.clipped_samples = pr.clipped;
    m.R_hat = c.R_hat;
  }
  if (!predicted) m.J = OperationMetrics::kNaN;

  bool told = false;
  std::string tell_error;
  if (slot->kind == PlayedKind::planned) {
    // A stand-in was not asked by the strategy (its ask is still running): nothing to tell.
    if (!stand_in_) {
      const StrategyStatus st = cycle_->observe(*strategy_, slot->planned, c);
      told = st.ok();
      if (!st.ok()) {
        tell_error = st.message;
        plugin_error("tell", st.message, st.code, slot->operation);
      }
    }
    ask_outstanding_ = false;
  }
  // Only operations the strategy planned say anything about its model: stand-ins, paused and safe profiles
  // are not judged (a NaN J never counts anyway).
  if (slot->kind == PlayedKind::planned && predicted)
    observe_adequacy(slot->operation, m.J, c, slot->planned.profile, slot->planned.used(7));
  // §5: the next operation uses this operation's R̂. A failed measurement (NaN) keeps the previous one, and
  // so does an implausible one, which is counted and reported as a plant error: a resistance off by orders of
  // magnitude would otherwise clip the whole next profile at the supply limit, or become θ7 as it is.
  Counters& n = state_.counters;
  bool R_hat_rejected = false;
  if (!std::isnan(c.R_hat)) {
    std::string why;
    if (plausible_R_hat(c.R_hat, &why)) {
      const bool changed = c.R_hat != R_hat_;
      R_hat_ = c.R_hat;
      if (changed && state_.alarm) publish_safe();  // the safe records carry the R̂ in effect
    } else {
      R_hat_rejected = true;
      ++n.R_hat_rejected;
      plant_error(slot->operation, "capture of operation " + std::to_string(slot->operation) + ": " + why);
    }
  }

  switch (slot->kind) {
    case PlayedKind::planned: n.fallbacks += slot->planned.fallback ? 1 : 0; break;
    case PlayedKind::late: ++n.late; break;
    case PlayedKind::paused: ++n.paused; break;
    case PlayedKind::safe: ++n.safe; break;
    case PlayedKind::unknown: ++n.unknown_profile; break;
  }
  if (m.clipped_samples > 0) ++n.clipped_operations;
  const bool closed_known = slot->has_truth || c.closed_known;
  if (closed_known) {
    if (!m.closed_in_window) {
      ++n.not_closed;
      ++state_.consecutive_failures;
    } else {
      state_.consecutive_failures = 0;
    }
    if (m.failure) ++n.failures;
    if (!state_.alarm && state_.consecutive_failures >= options_.max_consecutive_failures)
      raise_alarm(std::to_string(state_.consecutive_failures) +
                  " consecutive operations not closed in the window: the safe profile (constant " +
                  std::to_string(cfg.pull_in.rated_voltage) + " V) is played until `reset`");
  }
  state_.operations = slot->operation;

  // The record names the strategy that planned (and was told) this operation, even when a change takes effect
  // at this boundary.
  RecordInput in;
  in.slot = slot;
  in.metrics = &m;
  in.ground_truth = slot->has_truth;
  in.problem = &strategy_->problem();
  in.strategy = spec_.id;
  in.told = told;
  in.strategy_error = tell_error;
  in.alarm = state_.alarm;
  in.consecutive_failures = state_.consecutive_failures;
  in.R_hat_rejected = R_hat_rejected;
  in.time = unix_now();
  WorkerOutput o;
  o.kind = WorkerOutput::Kind::record;
  o.operation = slot->operation;
  o.body = make_record(in);

  if (!ask_outstanding_) boundary();
  const std::int64_t t1 = proto::monotonic_ns();
  o.body["compute_us"] = static_cast<double>(t1 - slot->captured_ns) / 1e3;
  o.body["adapt_us"] = static_cast<double>(t1 - t0) / 1e3;
  o.state = snapshot();

  shared_.returned_ops.push(slot);
  shared_.wake_executor.signal();
  refresh_status();
  out_.push(std::move(o));
}

bool AdaptationWorker::take_commands() {
  bool any = false;
  for (WorkerCommand& c : commands_.take_all()) {
    any = true;
    ++commands_seen_;
    if (c.kind == WorkerCommand::Kind::reset) {
      // The alarm is cleared at once; a strategy reset waits for the boundary like any strategy change.
      if (state_.alarm) event("alarm", {{"active", false}, {"reason", "reset"}});
      state_.alarm = false;
      state_.alarm_reason.clear();
      state_.consecutive_failures = 0;
      shared_.safe_mode.store(false, std::memory_order_release);
      shared_.wake_executor.signal();
      WorkerOutput o;
      o.kind = WorkerOutput::Kind::state;
      o.operation = state_.operations;
      o.state = snapshot();
      out_.push(std::move(o));
      if (!c.reset_strategy) continue;
    }
    pending_.push_back(std::move(c));
  }
  if (any) {
    refresh_status();
    shared_.wake_supervisor.signal();  // it may be waiting to confirm a command (reset)
  }
  return any;
}

void AdaptationWorker::run() {
  for (;;) {
    reclaim();
    ExecutorMessage m;
    // Commands are taken before each operation: one the supervisor sent before an operation was handed over
    // applies at that operation's boundary, not one later.
    bool did = take_commands();
    while (shared_.to_worker.pop(&m)) {
      did = true;
      if (m.kind == ExecutorMessage::Kind::power_up_resistance) {
        if (!have_R_hat_) {
          R_hat_ = planned_R_hat_ = m.R_hat;
          have_R_hat_ = true;
          if (!std::isfinite(power_up_R_hat_)) power_up_R_hat_ = m.R_hat;
          publish_safe();  // the one of start() had no R̂ for θ7
        }
      } else {
        process(m.slot);
      }
      take_commands();
    }
    if (!started_ && have_R_hat_) {
      apply_pending();
      plan_next(R_hat_);
      publish_best();
      started_ = true;
    } else if (started_ && !ask_outstanding_ && !pending_.empty()) {
      boundary();
    }
    if (did) refresh_status();
    if (shared_.executor_done.load() && shared_.to_worker.empty()) break;
    pollfd p{shared_.wake_worker.fd(), POLLIN, 0};
    if (::poll(&p, 1, 250) > 0) shared_.wake_worker.drain();
  }
  // An ask still running at the stop is waited for daemon.safety.stop_timeout, then abandoned: the plugin's
  // thread cannot be interrupted, so it is left running (and the strategy with it) until the process exits.
  // Nothing is lost: the state file holds the strategy from before that ask (save_state waits for answers),
  // which a restart asks again.
  if (asker_.busy() && !asker_.wait(options_.stop_timeout)) {
    abandoned_ = true;
    char m[200];
    std::snprintf(m, sizeof m,
                  "no answer at the stop after %.2f s (daemon.safety.stop_timeout %.3g s): the ask is abandoned; the "
                  "state file keeps the strategy from before it",
                  asker_.running_s(), options_.stop_timeout);
    plugin_error("ask", m, nullptr, shared_.next_operation.load());
  }
  shared_.worker_done.store(true);
  shared_.wake_supervisor.signal();
}

}  // namespace r2r::daemon
