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
// The first turn of a run has no capture to count the budget from: the worker waits this long (or the budget,
// if longer) for it before the plant starts, so that a restart does not begin with late operations.
constexpr double kStartPatience = 1.0;  // s
// The share of the budget that the worker waits for the strategy's answer before it makes the fallback, the
// best θ̂'s profile (≈ 20 µs): a fast answer's profile is made first, a late one finds the fallback ready.
constexpr double kFallbackAfter = 0.5;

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
  s.budget = o.budget;
  // Checked at start and on reload, where a name that does not resolve is a config error; here it would
  // refuse every driver (fail closed).
  std::string why;
  if (!o.resolve_driver_peer(&s.driver_uid, &s.driver_gid, &why)) {
    s.driver_uid = static_cast<uid_t>(-1);
    s.driver_gid = static_cast<gid_t>(-1);
  }
  s.f_s = c.timeline.f_s;
  s.samples = c.timeline.samples();
  s.flux_actuation = c.actuation == Actuation::flux;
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
      runner_(shared.wake_worker, config_->timeline.samples()),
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
      plan_R_hat_(0),
      state_(std::move(setup.state)) {
  for (std::size_t k = 0; k < kPlanSlots; ++k) {
    plans_.push_back(std::make_unique<PlanSlot>(samples_));
    free_plans_.push_back(plans_.back().get());
  }
  if (!(std::isfinite(planned_R_hat_) && planned_R_hat_ > 0.0)) planned_R_hat_ = R_hat_;
  plan_R_hat_ = planned_R_hat_;
  if (!(std::isfinite(power_up_R_hat_) && power_up_R_hat_ > 0.0)) power_up_R_hat_ = have_R_hat_ ? R_hat_ : std::nan("");
  if (state_.last_used) cycle_->set_last_used(*state_.last_used);
  shared_.safe_mode.store(state_.alarm);
  reset_adequacy();
  // Before any turn: the best θ̂ for the plans made before the first answer (the runner's thread is idle).
  Theta best;
  double cost = 0.0;
  const StrategyStatus st = strategy_->best(&best, &cost);
  if (st.ok())
    best_ = best, best_cost_ = cost;
  else
    plugin_error("best", st.message, st.code, state_.operations);
}

void AdaptationWorker::reset_adequacy() {
  // The simulator's sensor is configured; a driver's noise is estimated from the pre-flux unless adequacy.sigma
  // says what it is.
  const Config& c = *config_;
  const AdequacyOptions o = options_.plant == PlantKind::sim ? c.adequacy_for_simulator() : c.adequacy;
  adequacy_.emplace(o, c.timeline.f_s, static_cast<int>(std::lround(c.timeline.t_p * c.timeline.f_s)));
}

void AdaptationWorker::observe_adequacy(std::int64_t operation, double J, const Capture& c, const Profile& profile,
                                        const Theta& used) {
  // Under flux actuation the voltage the coil saw is the driver loop's (Capture::u), as in the Monte Carlo.
  const std::vector<double>& u = c.u.empty() ? profile.u : c.u;
  const AdequacyState& a = adequacy_->observe(operation, J, c.i, profile.y2_hat, u, used(7), used(Theta::kEddy));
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

void AdaptationWorker::plugin_error(const char* call, const std::string& message, json code,
                                    std::int64_t operation) {
  ++state_.counters.strategy_errors;
  last_error_ = {{"name", "PluginError"}, {"strategy", spec_.id}, {"call", call},       {"code", std::move(code)},
                 {"message", message},    {"operation", operation}, {"time", unix_now()}};
  event("strategy_error", last_error_);
}

void AdaptationWorker::publish_next(const StrategyRunner::Result& r, double R_hat) {
  PlanSlot* p = free_plan();
  if (p == nullptr) return;  // cannot happen with kPlanSlots; the executor would serve best θ̂ (late)
  p->kind = PlanKind::next;
  PlannedOperation& planned = p->planned;
  const StrategyProblem& problem = strategy_->problem();
  cycle_->begin(shared_.next_operation.load(), &planned);
  bool accepted = false;
  if (r.ask.ok()) {
    accepted = cycle_->accept(problem, r.theta, R_hat, &planned);
  } else {
    plugin_error("ask", r.ask.message, r.ask.code, planned.operation);
    cycle_->reject(problem, "ask failed: " + r.ask.message, R_hat, &planned);
  }
  if (!accepted) cycle_->fall_back(problem, best_ ? &*best_ : nullptr, R_hat, &planned);
  p->reason.set(planned.fallback_reason);
  p->crc = proto::profile_crc(planned.profile.u);
  p->planned_ns = proto::monotonic_ns();
  planned_R_hat_ = R_hat;
  next_published_ = true;
  next_ready_ns_ = p->planned_ns;
  shared_.next_plans.push(p);
  shared_.wake_executor.signal();
}

std::int64_t AdaptationWorker::publish_best() {
  PlanSlot* p = free_plan();
  if (p == nullptr) return 0;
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
      if (!shared_.best_plans.push(p)) {  // as in publish_safe
        free_plans_.push_back(p);
        return 0;
      }
      shared_.wake_executor.signal();
      return p->planned_ns;
    }
  }
  free_plans_.push_back(p);  // nothing feasible: the executor keeps its previous best
  return 0;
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
  std::fill(pr.x3_ref.begin(), pr.x3_ref.end(), std::nan(""));  // no flux reference: a voltage in either actuation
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
  st.budget_s = options_.budget;
  st.busy_since_ns = busy_since_ns_;
  st.answer_with_plant = next_published_;
  st.turns = turns_;
  st.last_turn_s = last_turn_s_;
  st.max_turn_s = max_turn_s_;
  board_.set(std::move(st));
}

void AdaptationWorker::apply_reload(const WorkerCommand& c, std::optional<StrategyInstance>* replacement) {
  const Config& nc = *c.config;
  const Config& oc = *config_;
  if (c.strategy && c.strategy->has_value()) {
    *replacement = std::move(*c.strategy);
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

std::optional<StrategyInstance> AdaptationWorker::apply_pending() {
  // Only between turns (the runner is idle): a new strategy is made here, and the caller lets the old one
  // take its last tell before it is destroyed.
  std::optional<StrategyInstance> replacement;
  for (WorkerCommand& c : pending_) {
    switch (c.kind) {
      case WorkerCommand::Kind::select_strategy:
        if (c.strategy && c.strategy->has_value()) {
          const std::string old = spec_.id;
          replacement = std::move(*c.strategy);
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
        replacement = std::move(made.instance);
        fingerprint_ = made.fingerprint;
        version_ = made.version;
        event("strategy", {{"from", spec_.id}, {"to", spec_.id}, {"reset", true}});
        reset_adequacy();
        break;
      }
      case WorkerCommand::Kind::reload:
        apply_reload(c, &replacement);
        break;
    }
  }
  pending_.clear();
  return replacement;
}

void AdaptationWorker::begin_turn(const OpSlot* slot) {
  if (runner_.busy()) return;  // cannot happen: a turn starts only after the plant played the previous answer
  StrategyInstance* told = nullptr;
  if (slot != nullptr) {
    runner_.set_observation(cycle_->observation(slot->planned, slot->capture, slot->closed));
    told = &*strategy_;
    state_.strategy_untold = slot->operation;  // until this turn's save_state
  }
  // A boundary: strategy.select, reset --strategy and a reload take effect now. The strategy that planned the
  // operation just played is told it (its last tell), the new one plans the next.
  if (!pending_.empty()) {
    if (std::optional<StrategyInstance> next = apply_pending()) {
      retired_ = std::move(strategy_);
      strategy_ = std::move(next);
      if (told != nullptr) told = &*retired_;
      best_.reset();  // the old strategy's best is not the new one's (fallbacks: the last θ̂ played)
      state_.strategy_untold = 0;  // the new strategy's state does not depend on that tell
    }
  }
  busy_since_ns_ = proto::monotonic_ns();
  runner_.start({told, slot != nullptr ? slot->operation : 0, &*strategy_});
}

bool AdaptationWorker::wait_for_turn(std::int64_t deadline_ns, bool answer) {
  // In slices, so that a stop is not held up by a long budget (a stop waits for the turn anyway, bounded by
  // daemon.safety.stop_timeout).
  for (;;) {
    const std::int64_t until = std::min(deadline_ns, proto::monotonic_ns() + 250'000'000);
    if (answer ? runner_.wait_answer_until(until) : runner_.wait_until(until)) return true;
    if (proto::monotonic_ns() >= deadline_ns || shared_.stop.load(std::memory_order_acquire)) return false;
  }
}

AdaptationWorker::TurnEnd AdaptationWorker::take_answer() {
  StrategyRunner::Result r = runner_.take_answer();
  busy_since_ns_ = 0;
  retired_.reset();  // its last tell is done
  TurnEnd end;
  end.strategy_us = static_cast<double>(r.asked_ns - r.started_ns) / 1e3;
  end.started_ns = r.started_ns, end.woke_ns = r.woke_ns, end.told_ns = r.told_ns, end.best_ns = r.best_ns;
  end.asked_ns = r.asked_ns;
  last_turn_s_ = end.strategy_us / 1e6;
  max_turn_s_ = std::max(max_turn_s_, last_turn_s_);
  ++turns_;
  if (r.operation != 0 && !r.tell.ok()) {
    plugin_error("tell", r.tell.message, r.tell.code, r.operation);
    end.told = false;
    end.tell_error = r.tell.message;
  }
  if (r.best.ok()) {
    best_ = r.best_theta;
    best_cost_ = r.best_cost;
  } else {
    best_.reset();
    plugin_error("best", r.best.message, r.best.code, state_.operations);
  }
  // Only the strategy's plan: the plant's fallback, the best θ̂'s profile, is the caller's.
  publish_next(r, plan_R_hat_);
  return end;
}

std::int64_t AdaptationWorker::take_saved() {
  StrategyRunner::Saved s = runner_.take_saved();
  if (s.save.ok()) {
    state_.strategy_state = std::move(s.state);
    state_.strategy_untold = 0;
  } else {
    plugin_error("save_state", s.save.message, s.save.code, state_.operations);
  }
  return s.saved_ns;
}

AdaptationWorker::TurnEnd AdaptationWorker::finish_turn() {
  TurnEnd end;
  if (!runner_.saving()) end = take_answer();
  end.saved_ns = take_saved();
  return end;
}

void AdaptationWorker::start() {
  publish_safe();
  if (have_R_hat_) {
    // The first plan after a restart is the one the previous run had outstanding: same state, same R̂.
    plan_R_hat_ = planned_R_hat_;
    begin_turn(nullptr);
    const double patience = std::max(kStartPatience, options_.budget);
    if (wait_for_turn(proto::monotonic_ns() + static_cast<std::int64_t>(patience * 1e9))) finish_turn();
    publish_best();
    started_ = true;
  }
  refresh_status();
}

// What r2rd knows of the armature at t_f (§11 "What a real driver can know"): a driver's own measurement when it
// reports one (an end switch, an auxiliary contact), else the closed detector on the voltage and current. Never
// the simulator's state: that stays in the record as the ground truth.
namespace {
ClosedDetection read_armature(const OpSlot& slot, double f_s) {
  if (!slot.has_truth && slot.capture.closed_known) {
    ClosedDetection reported;
    reported.known = true;
    reported.closed = slot.capture.closed;
    return reported;
  }
  // A replayed capture whose profile was not identified: neither the voltage nor the θ̂ is known.
  if (slot.kind == PlayedKind::unknown) return {};
  return read_closed(slot.planned, slot.capture, f_s);
}
}  // namespace

void AdaptationWorker::process(OpSlot* slot) {
  take_commands();
  const std::int64_t t0 = proto::monotonic_ns();
  const Config& cfg = *config_;
  const Capture& c = slot->capture;
  slot->closed = read_armature(*slot, cfg.timeline.f_s);
  const bool predicted = slot->kind != PlayedKind::safe && slot->kind != PlayedKind::unknown;
  // The record names the strategy that planned (and is told) this operation, even when a change takes effect
  // at this boundary.
  const std::string planned_by = spec_.id;

  const std::int64_t budget_ns = static_cast<std::int64_t>(options_.budget * 1e9);
  const std::int64_t deadline_ns = slot->captured_ns + budget_ns;
  std::int64_t waited_ns = 0, seen_ns = 0;
  auto wait = [&](std::int64_t until_ns, bool answer) {
    const std::int64_t from = proto::monotonic_ns();
    const bool done = wait_for_turn(until_ns, answer);
    seen_ns = proto::monotonic_ns();
    waited_ns += seen_ns - from;
    return done;
  };
  // This operation played the answer of a turn whose save_state has not ended (it normally ends microseconds
  // after the answer, see below): only an idle runner takes the next turn, so it is waited for within the
  // first part of the budget. If it still runs then, this operation is not told (its measurement is lost to
  // the strategy) and, once the save has ended, the strategy is asked again: its ask is pure, so it asks the
  // θ̂ just played, and the next operation plays and tells it (docs/daemon.md, "The pairing rule").
  if (slot->kind == PlayedKind::planned && runner_.saving() &&
      wait(slot->captured_ns + static_cast<std::int64_t>(kFallbackAfter * budget_ns), false))
    take_saved();
  // First the strategy's turn, so that it runs while the rest is computed here: an operation that played the
  // strategy's ask (or its §7 fallback) is told; the others (late, paused, safe, unknown) were not asked.
  const bool turn = slot->kind == PlayedKind::planned && !runner_.busy();
  if (slot->kind == PlayedKind::planned) next_published_ = false;  // its plan is used (not told: ask again)
  if (turn) begin_turn(slot);
  // A change at this boundary moved the strategy that planned this operation to retired_, for its last tell:
  // the record keeps a copy of its problem (retired_ goes when the turn is taken).
  std::optional<StrategyProblem> retired_problem;
  if (turn && retired_) retired_problem = retired_->problem();
  const StrategyProblem& planned_problem = retired_problem ? *retired_problem : strategy_->problem();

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
  plan_R_hat_ = R_hat_;

  switch (slot->kind) {
    case PlayedKind::planned: n.fallbacks += slot->planned.fallback ? 1 : 0; break;
    case PlayedKind::late: ++n.late; break;
    case PlayedKind::paused: ++n.paused; break;
    case PlayedKind::safe: ++n.safe; break;
    case PlayedKind::unknown: ++n.unknown_profile; break;
  }
  // The safety alarm counts what r2rd reads of the armature, as a strategy is told it.
  if (slot->closed.known) {
    if (!slot->closed.closed) {
      ++n.not_closed;
      ++state_.consecutive_failures;
    } else {
      state_.consecutive_failures = 0;
    }
    if (!state_.alarm && state_.consecutive_failures >= options_.max_consecutive_failures)
      raise_alarm(std::to_string(state_.consecutive_failures) +
                  " consecutive operations not closed in the window: the safe profile (constant " +
                  std::to_string(cfg.pull_in.rated_voltage) + " V) is played until `reset`");
  }
  state_.operations = slot->operation;

  // The next operation's profile: the strategy's answer if its turn ends within the budget after this capture.
  // The fallback, the best θ̂'s profile with this capture's R̂, is what the plant plays if it needs a profile
  // before the answer comes: made at once when the turn has not answered within the first part of the budget,
  // else after the strategy's plan (off the capture → profile path; paused and later late operations use it).
  const bool early = turn && wait(slot->captured_ns + static_cast<std::int64_t>(kFallbackAfter * budget_ns), true);
  const std::int64_t best_ns = early ? 0 : publish_best();
  const bool in_time = early || (turn && wait(deadline_ns, true));
  const std::int64_t answer_seen_ns = seen_ns;
  TurnEnd end;
  if (in_time) end = take_answer();
  if (early) publish_best();
  // When the first profile the plant may play for the next operation was ready: the strategy's plan when it
  // came first (or by the deadline), else the best θ̂'s.
  std::int64_t ready_ns = best_ns;
  if (in_time && (early || next_ready_ns_ <= deadline_ns))
    ready_ns = next_ready_ns_;
  else if (!turn && next_published_)
    ready_ns = slot->captured_ns;  // a late answer's plan was with the plant before this capture
  if (turn && !in_time) ++n.late_answers;
  if (ready_ns > deadline_ns) ++n.deadline_missed;  // 0: nothing feasible, the plant keeps its previous best

  // The operation's metrics, for its record and the adequacy monitor: after the next profile, which does not
  // need them (its θ7 is this capture's R̂, the strategy computes its own cost from the observation).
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
    m.clipped_samples = c.u.empty() ? pr.clipped : c.clipped;  // flux actuation: the driver loop's rails
    m.R_hat = c.R_hat;
  }
  if (!predicted) m.J = OperationMetrics::kNaN;
  if (m.clipped_samples > 0) ++n.clipped_operations;
  if (slot->closed.known && m.failure) ++n.failures;

  // Only operations the strategy planned say anything about its model: late, paused and safe profiles are not
  // judged (a NaN J never counts anyway). After the next profile: it does not change it.
  if (slot->kind == PlayedKind::planned && predicted)
    observe_adequacy(slot->operation, m.J, c, slot->planned.profile, slot->planned.used);

  // The turn's save_state ran while the plan and the fallback were made: the record carries the state it saved
  // when it has ended by then (else the state from before the turn, with strategy_untold, and the state after
  // it is written when the save ends; "Persistence").
  if (in_time && runner_.saving() && wait(deadline_ns + budget_ns, false)) end.saved_ns = take_saved();

  RecordInput in;
  in.slot = slot;
  in.metrics = &m;
  in.ground_truth = slot->has_truth;
  in.problem = &planned_problem;
  in.strategy = planned_by;
  // Handed to the strategy: a late turn's tell that fails afterwards is a PluginError, this record being gone.
  in.told = turn && end.told;
  in.strategy_error = end.tell_error;
  in.alarm = state_.alarm;
  in.consecutive_failures = state_.consecutive_failures;
  in.R_hat_rejected = R_hat_rejected;
  in.time = unix_now();
  WorkerOutput o;
  o.kind = WorkerOutput::Kind::record;
  o.operation = slot->operation;
  o.body = make_record(in);
  o.body["answer_late"] = turn && !in_time;
  if (in_time) {
    o.body["strategy_us"] = end.strategy_us;
    // Where capture → the strategy's plan went, piece by piece (docs/performance.md#daemon).
    auto us = [](std::int64_t from, std::int64_t to) { return static_cast<double>(to - from) / 1e3; };
    // begin .. plan add up to capture → the strategy's plan; save ran after the answer, off that path.
    o.body["turn_us"] = {{"begin", us(slot->captured_ns, end.started_ns)},
                         {"wake", us(end.started_ns, end.woke_ns)},
                         {"tell", us(end.woke_ns, end.told_ns)},
                         {"best", us(end.told_ns, end.best_ns)},
                         {"ask", us(end.best_ns, end.asked_ns)},
                         {"seen", us(end.asked_ns, answer_seen_ns)},
                         {"plan", us(answer_seen_ns, next_ready_ns_)},
                         {"save", end.saved_ns > 0 ? json(us(end.asked_ns, end.saved_ns)) : json(nullptr)}};
  }
  if (ready_ns > 0)
    o.body["compute_us"] = static_cast<double>(std::max<std::int64_t>(0, ready_ns - slot->captured_ns)) / 1e3;
  o.body["adapt_us"] = static_cast<double>(proto::monotonic_ns() - t0 - waited_ns) / 1e3;
  o.body["received_us"] = static_cast<double>(t0 - slot->captured_ns) / 1e3;
  // Capture → the worker's poll returned, when the capture came while it slept; null when it was still on
  // earlier work (then all of received_us is that work).
  const bool asleep = slept_ns_ <= slot->captured_ns && slot->captured_ns <= woke_ns_;
  o.body["woke_us"] = asleep ? json(static_cast<double>(woke_ns_ - slot->captured_ns) / 1e3) : json(nullptr);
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
          R_hat_ = planned_R_hat_ = plan_R_hat_ = m.R_hat;
          have_R_hat_ = true;
          if (!std::isfinite(power_up_R_hat_)) power_up_R_hat_ = m.R_hat;
          publish_safe();  // the one of start() had no R̂ for θ7
        }
      } else {
        process(m.slot);
      }
      take_commands();
    }
    if (runner_.answered()) {
      // A late answer: it becomes the next plan now.
      take_answer();
      did = true;
    }
    if (runner_.finished()) {
      // A late turn's save (or one that ended after its record): the state it saved is persisted (the records
      // went before it, with the state from before this turn).
      take_saved();
      WorkerOutput o;
      o.kind = WorkerOutput::Kind::state;
      o.operation = state_.operations;
      o.state = snapshot();
      out_.push(std::move(o));
      did = true;
    }
    if (!started_ && have_R_hat_) {
      begin_turn(nullptr);  // applies what is pending
      const double patience = std::max(kStartPatience, options_.budget);
      if (wait_for_turn(proto::monotonic_ns() + static_cast<std::int64_t>(patience * 1e9))) finish_turn();
      publish_best();
      started_ = true;
    } else if (started_ && !runner_.busy() && !next_published_) {
      begin_turn(nullptr);  // no plan is out (a plan slot was missing): ask again
    }
    if (did) refresh_status();
    if (shared_.executor_done.load() && shared_.to_worker.empty()) break;
    pollfd p{shared_.wake_worker.fd(), POLLIN, 0};
    slept_ns_ = proto::monotonic_ns();
    const int ready = ::poll(&p, 1, 250);
    woke_ns_ = proto::monotonic_ns();
    if (ready > 0) shared_.wake_worker.drain();
  }
  // A turn still running at the stop is waited for daemon.safety.stop_timeout, then abandoned: the plugin's
  // thread cannot be interrupted, so it is left running (and the strategy with it) until the process exits.
  // Nothing is lost: the state file holds the strategy from before that turn, which a restart asks again.
  if (runner_.busy()) {
    const auto stop_ns = static_cast<std::int64_t>(options_.stop_timeout * 1e9);
    if (runner_.wait_until(proto::monotonic_ns() + stop_ns)) {
      finish_turn();
      WorkerOutput o;
      o.kind = WorkerOutput::Kind::state;
      o.operation = state_.operations;
      o.state = snapshot();
      out_.push(std::move(o));
    } else {
      abandoned_ = true;
      char text[200];
      const bool saving = runner_.saving() || runner_.answered();  // else its tell, best or ask
      std::snprintf(text, sizeof text,
                    "%s at the stop after %.2f s (daemon.safety.stop_timeout %.3g s): the call is abandoned; "
                    "the state file keeps the strategy from before it",
                    saving ? "save_state has not returned" : "no answer", runner_.running_s(), options_.stop_timeout);
      plugin_error(saving ? "save_state" : "ask", text, nullptr, shared_.next_operation.load());
    }
  }
  shared_.worker_done.store(true);
  shared_.wake_supervisor.signal();
}

}  // namespace r2r::daemon
