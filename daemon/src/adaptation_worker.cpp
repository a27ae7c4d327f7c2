#include "adaptation_worker.hpp"

#include <poll.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "config_diff.hpp"
#include "driver_chain.hpp"
#include "driver_executor.hpp"
#include "driver_protocol.hpp"
#include "frame_io.hpp"
#include "operation_record.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r::daemon {

using nlohmann::json;

namespace {

constexpr std::size_t kPlanSlots = 16;  // next (1) + best and safe (ring 4 + held 1 each) + spares
// The first turn of a run has no capture to count the budget from: the worker waits this long (or the budget,
// if longer) for it before the plant starts, so that a restart does not begin with late operations.
constexpr double kStartPatience = 1.0;  // s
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
      pipeline_(pipeline_options(), std::nan(""), std::nan("")),
      runner_(shared.wake_worker, config_->timeline.samples()),
      spec_(std::move(setup.spec)),
      config_spec_(std::move(setup.config_spec)),
      fingerprint_(std::move(setup.strategy.fingerprint)),
      version_(std::move(setup.strategy.version)),
      cycle_(std::make_unique<OperationCycle>(config_->timeline, config_->supply, config_->chain, config_->actuation)),
      samples_(config_->timeline.samples()),
      planned_R_hat_(setup.state.planned_R_hat),
      have_R_hat_(std::isfinite(setup.state.R_hat) && setup.state.R_hat > 0.0),
      plan_R_hat_(0),
      state_(std::move(setup.state)) {
  for (std::size_t k = 0; k < kPlanSlots; ++k) {
    plans_.push_back(std::make_unique<PlanSlot>(samples_));
    free_plans_.push_back(plans_.back().get());
  }
  // The restored R̂ (NaN until the power-up measurement) and the centre of its plausible range.
  const double R_hat = state_.R_hat;
  double power_up = state_.power_up_R_hat;
  if (!(std::isfinite(planned_R_hat_) && planned_R_hat_ > 0.0)) planned_R_hat_ = R_hat;
  plan_R_hat_ = planned_R_hat_;
  if (!(std::isfinite(power_up) && power_up > 0.0)) power_up = have_R_hat_ ? R_hat : std::nan("");
  pipeline_.set_R_hat(R_hat);
  pipeline_.set_power_up_R_hat(power_up);
  if (state_.last_used) cycle_->set_last_used(*state_.last_used);
  chain_in_use(*config_, hello_chain_, &chain_sources_);
  shared_.safe_mode.store(state_.alarm);
  // Before any turn: the best θ̂ for the plans made before the first answer (the runner's thread is idle).
  Theta best;
  double cost = 0.0;
  const StrategyStatus st = strategy_->best(&best, &cost);
  if (st.ok())
    best_ = best, best_cost_ = cost;
  else
    plugin_error("best", st.message, st.code, state_.operations);
}

void AdaptationWorker::use_chain(const Config& config) {
  const MeasurementChainOptions chain = chain_in_use(config, hello_chain_, &chain_sources_);
  if (chain.text() == cycle_->chain().options().text() && config.actuation == cycle_->actuation()) return;
  const Theta last = cycle_->last_used();
  cycle_ = std::make_unique<OperationCycle>(config.timeline, config.supply, chain, config.actuation);
  if (last.all_finite() && last(1) != 0.0) cycle_->set_last_used(last);
  pipeline_.set_chain(chain);
  // A strategy that predicts the current itself (ceres) reads it through its problem's sensor, which the config
  // made: a sensor only the driver's hello reports reaches the plans and the pipeline, not that strategy.
  MeasurementChainOptions told;
  told.current_sensor = strategy_->problem().sensor;
  event("chain", {{"in_use", chain.text()}, {"sources", chain_sources_}, {"strategy_sensor", told.text()}});
}

PipelineOptions AdaptationWorker::pipeline_options() const {
  const Config& c = *config_;
  PipelineOptions o;
  o.timeline = c.timeline;
  o.contact = c.plant.contact;
  // The simulator's sensor is configured; a driver's noise is estimated from the pre-flux unless adequacy.sigma
  // says what it is.
  o.adequacy = options_.plant == PlantKind::sim ? c.adequacy_for_simulator() : c.adequacy;
  o.R_hat_factor = options_.R_hat_factor;
  o.R_hat_tolerance = options_.R_hat_tolerance;
  // The safety alarm counts the readings: through the identified model, not the strategy's θ̂, once trusted.
  o.identified_reading = true;
  o.nominal = strategy_->problem().theta_nominal;
  o.theta_directions = true;  // the structure is reported (status, journal): "theta" when not converged
  o.chain = chain_in_use(c, hello_chain_, nullptr);
  // The consistency verdict (adequacy.consistency): the played θ̂ against the held-open model, never R2R-DM's.
  o.adapted = strategy_->problem().adapted_or_default();
  o.theta_models_current = theta_models_current(strategy_->plugin().id);
  return o;
}

void AdaptationWorker::reset_adequacy() { pipeline_.reset_adequacy(pipeline_options().adequacy); }

void AdaptationWorker::adequacy_event(const OperationOutcome& outcome) {
  const AdequacyState& a = pipeline_.adequacy().state();
  if (!outcome.judged) return;
  if (a.sigma_suspect_raised || a.sigma_suspect_cleared) {
    const AdequacyOptions& o = pipeline_.adequacy().options();
    event("noise_estimate", {{"suspect", a.sigma_suspect},
                             {"operation", outcome.operation},
                             {"reason", a.sigma_reason},
                             {"sigma_estimate", number(a.sigma_estimate)},
                             {"sigma_reference", number(a.sigma_reference)},
                             {"sigma_min", number(o.sigma_min)},
                             {"sigma_max", number(o.sigma_max)},
                             {"sigma_jump", o.sigma_jump}});
  }
  consistency_event(outcome);
  if (!a.raised && !a.cleared) return;
  // Once per transition: the event stream and the journal (the supervisor logs every event once).
  event("model_inadequate", {{"active", a.inadequate},
                             {"operation", outcome.operation},
                             {"ratio", number(a.ratio)},
                             {"J", number(a.J_low)},
                             {"J_noise", number(a.J_noise)},
                             {"sigma", number(a.sigma)},
                             {"sigma_estimated", a.sigma_estimated},
                             {"structure", a.structure.regressor},
                             {"correlation", number(a.structure.correlation)}});
}

// The consistency verdict's transitions (`theta_inconsistent`): a verdict of its own, not the J alarm's.
void AdaptationWorker::consistency_event(const OperationOutcome& outcome) {
  const ConsistencyState& c = pipeline_.consistency().state();
  if (!pipeline_.consistency_enabled() || (!c.raised && !c.cleared)) return;
  event("theta_inconsistent", {{"active", c.inconsistent},
                               {"operation", outcome.operation},
                               {"worst", c.worst},
                               {"excess", number(c.excess)},
                               {"deviation", consistency_components(c.deviation)},
                               {"allowed", consistency_components(c.allowed)}});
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
PersistedState AdaptationWorker::snapshot() const {
  PersistedState s = state_;
  s.R_hat = pipeline_.R_hat();
  s.planned_R_hat = planned_R_hat_;
  s.power_up_R_hat = pipeline_.power_up_R_hat();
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
    st.best = normalised(*best_, pipeline_.R_hat());
    st.best_cost = best_cost_;
  }
  st.last_error = last_error_;
  st.R_hat = pipeline_.R_hat();
  st.alarm = state_.alarm;
  st.alarm_reason = state_.alarm_reason;
  st.adequacy = pipeline_.adequacy().state(), st.adequacy_factor = pipeline_.adequacy().options().factor;
  st.consistency = pipeline_.consistency().state(), st.consistency_enabled = pipeline_.consistency_enabled();
  const ReadingModel& rm = pipeline_.reading_model();
  const std::array<double, 3> spread = rm.spread();
  st.reading = {rm.known(),    rm.trusted(), rm.residual_rms(), rm.noise(), rm.theta()(5), rm.theta()(6),
                rm.theta()(8), rm.drop(),    spread[0],         spread[1],   spread[2]};
  st.consecutive_failures = state_.consecutive_failures;
  st.counters = state_.counters;
  st.processed = state_.operations;
  for (const auto& c : pending_) {
    if (c.kind == WorkerCommand::Kind::select_strategy) st.pending.push_back("strategy " + c.spec.id);
    if (c.kind == WorkerCommand::Kind::reset) st.pending.push_back("strategy reset");
    if (c.kind == WorkerCommand::Kind::reload) st.pending.push_back("config reload");
  }
  st.waiting_for_R_hat = !have_R_hat_;
  st.R_hat_dispute = last_R_hat_dispute_;
  st.R_hat_disputing = R_hat_disputing_;
  st.R_hat_tolerance = pipeline_.options().R_hat_tolerance;
  st.R_capture = last_R_capture_;
  st.power_up_R_hat = pipeline_.power_up_R_hat();
  st.chain = cycle_->chain().options().text();
  st.chain_sources = chain_sources_;
  const SensorOffsetEstimate& offset = pipeline_.sensor_offset();
  st.sensor_offset = offset.known() ? offset.offset() : std::nan("");
  st.sensor_offset_uncertainty = offset.uncertainty();
  st.sensor_offset_samples = offset.samples();
  st.chain_contradiction = pipeline_.last().chain_contradiction;
  st.commands_seen = commands_seen_;
  st.budget_s = options_.budget;
  st.busy_since_ns = busy_since_ns_;
  st.answer_with_plant = next_published_;
  st.turns = turns_, st.turns_untold = turns_untold_;
  st.first_answer_pending = first_answer_pending_;
  st.before_first_answer = before_first_answer_;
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
    cycle_ = std::make_unique<OperationCycle>(nc.timeline, nc.supply, chain_in_use(nc, hello_chain_, nullptr),
                                              nc.actuation);
    if (last.all_finite() && last(1) != 0.0) cycle_->set_last_used(last);
  }
  use_chain(nc);
  auto* r = new ExecutorReconfig;
  r->settings = executor_settings(nc, c.options);
  if (c.options.plant == PlantKind::socket) {
    r->has_limits = true;
    r->limits = make_driver_limits(nc, c.options);
  }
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
  // The new timeline, contact rules, adequacy options and R̂ factor; R̂ itself carries over.
  pipeline_ = OperationPipeline(pipeline_options(), pipeline_.R_hat(), pipeline_.power_up_R_hat());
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
void AdaptationWorker::start() {
  publish_safe();
  if (have_R_hat_) {
    // The first plan after a restart is the one the previous run had outstanding: same state, same R̂.
    plan_R_hat_ = planned_R_hat_;
    begin_turn(nullptr, nullptr);
    const double patience = std::max(kStartPatience, options_.budget);
    if (wait_for_turn(proto::monotonic_ns() + static_cast<std::int64_t>(patience * 1e9))) finish_turn();
    publish_best();
    started_ = true;
  }
  refresh_status();
}

// The daemon's part of the pipeline's sequence for one operation.
struct AdaptationWorker::OperationHost final : PipelineHost {
  AdaptationWorker& w;
  OpSlot* slot;
  bool turn;       // this operation starts the strategy's turn (it played the strategy's ask)
  Waits* waits;
  Answer answer;   // the deadline rule's decision, once plan_next has run
  // A change at this boundary moves the strategy that planned this operation to retired_ for its last tell; the
  // record keeps a copy of its problem (retired_ goes when the turn is taken).
  std::optional<StrategyProblem> retired_problem;
  OperationHost(AdaptationWorker& worker, OpSlot* s, bool t, Waits* wt) : w(worker), slot(s), turn(t), waits(wt) {}

  // First the strategy's turn, so that it runs while the rest is computed here.
  void tell(const OperationOutcome& outcome) override {
    slot->closed = outcome.closed;
    if (!turn) return;
    w.begin_turn(slot, &outcome.observation);
    if (w.retired_) retired_problem = w.retired_->problem();
  }
  // With the next R̂ known: the counters and the safety alarm, then the next profile within the budget.
  void plan_next(const OperationOutcome& outcome) override {
    w.count_operation(*slot, outcome);
    answer = w.await_answer(*slot, turn, waits);
  }
};

void AdaptationWorker::process(OpSlot* slot) {
  take_commands();
  const std::int64_t t0 = proto::monotonic_ns();
  Waits waits;
  await_save_before_turn(*slot, &waits);
  // An operation that played the strategy's ask (or its §7 fallback) is told; the others (late, paused, safe,
  // unknown) were not asked.
  const bool turn = slot->kind == PlayedKind::planned && !runner_.busy();
  if (slot->kind == PlayedKind::planned) next_published_ = false;  // its plan is used (not told: ask again)
  // The record names the strategy that planned (and is told) this operation, even when a change takes effect
  // at this boundary.
  const std::string planned_by = spec_.id;

  CapturedOperation op;
  op.planned = &slot->planned;
  op.capture = &slot->capture;
  op.profile_known = slot->kind != PlayedKind::unknown;
  op.predicted = slot->kind != PlayedKind::safe && slot->kind != PlayedKind::unknown;
  op.judged = slot->kind == PlayedKind::planned;
  op.truth = slot->has_truth ? &slot->truth : nullptr;
  op.truth_rho = &slot->truth_rho;
  OperationHost host(*this, slot, turn, &waits);
  const OperationOutcome& out = pipeline_.process(op, host);
  adequacy_event(out);
  Counters& n = state_.counters;
  if (out.metrics.clipped_samples > 0) ++n.clipped_operations;
  if (out.closed.known && out.metrics.failure) ++n.failures;

  // The turn's save_state ran while the plan and the fallback were made: the record carries the state it saved
  // when it has ended by then (else the state from before the turn, with strategy_untold, and the state after
  // it is written when the save ends; "Persistence").
  Answer& answer = host.answer;
  const auto budget_ns = static_cast<std::int64_t>(options_.budget * 1e9);
  if (answer.in_time && runner_.saving() && timed_wait(&waits, answer.deadline_ns + budget_ns, false))
    answer.end.saved_ns = take_saved();

  WorkerOutput o;
  o.kind = WorkerOutput::Kind::record;
  o.operation = slot->operation;
  const StrategyProblem& planned_problem = host.retired_problem ? *host.retired_problem : strategy_->problem();
  o.body = operation_record(*slot, out, answer, planned_problem, planned_by, t0, waits);
  o.state = snapshot();
  shared_.returned_ops.push(slot);
  shared_.wake_executor.signal();
  refresh_status();
  out_.push(std::move(o));
}

void AdaptationWorker::count_operation(const OpSlot& slot, const OperationOutcome& outcome) {
  Counters& n = state_.counters;
  if (outcome.R_hat_rejected) {
    ++n.R_hat_rejected;
    plant_error(slot.operation, "capture of operation " + std::to_string(slot.operation) + ": " + outcome.R_hat_problem);
  } else if (outcome.R_hat_changed && state_.alarm) {
    publish_safe();  // the safe records carry the R̂ in effect
  }
  if (outcome.R_hat_disputed) {
    ++n.R_hat_disputed;
    last_R_hat_dispute_ = {{"operation", slot.operation},
                           {"R_hat", number(slot.capture.R_hat)},
                           {"R_hat_capture", number(outcome.R_hat_capture)},
                           {"message", outcome.R_hat_dispute}};
    // Said once when captures start to disagree (the journal and subscribers), every time in the counter and
    // the record.
    if (!R_hat_disputing_)
      event("plant", {{"kind", "R_hat_disputed"},
                      {"operation", slot.operation},
                      {"message", "capture of operation " + std::to_string(slot.operation) + ": " +
                                      outcome.R_hat_dispute}});
  }
  // The configured chain against what the captures show (stage 7): said when it starts and when it ends (the
  // journal and subscribers), in every record and in status meanwhile.
  if (outcome.chain_contradiction.empty() == chain_contradicted_) {
    chain_contradicted_ = !outcome.chain_contradiction.empty();
    event("plant", {{"kind", chain_contradicted_ ? "chain_contradicted" : "chain_agrees"},
                    {"operation", slot.operation},
                    {"message", chain_contradicted_ ? "capture of operation " + std::to_string(slot.operation) + ": " +
                                                          outcome.chain_contradiction
                                                    : "the captures agree with the configured chain again"}});
  }
  if (std::isfinite(outcome.R_hat_capture)) {
    R_hat_disputing_ = outcome.R_hat_disputed;
    last_R_capture_ = outcome.R_hat_capture;
  }
  plan_R_hat_ = outcome.R_hat;
  switch (slot.kind) {
    case PlayedKind::planned: n.fallbacks += slot.planned.fallback ? 1 : 0; break;
    case PlayedKind::late: ++n.late; break;
    case PlayedKind::paused: ++n.paused; break;
    case PlayedKind::safe: ++n.safe; break;
    case PlayedKind::unknown: ++n.unknown_profile; break;
  }
  if (first_answer_pending_ && slot.kind != PlayedKind::safe && ++before_first_answer_ == 1)
    event("strategy_waiting", {{"active", true},
                               {"strategy", spec_.id},
                               {"operation", slot.operation},
                               {"message", "operation " + std::to_string(slot.operation) +
                                               " played the best theta so far: the strategy " + spec_.id +
                                               " has not answered yet"}});
  // The safety alarm counts what r2rd reads of the armature, as a strategy is told it; also before the strategy's
  // first answer (the relay's protection does not wait for it), and then its reason says so.
  if (outcome.closed.known) {
    if (!outcome.closed.closed) {
      ++n.not_closed;
      ++state_.consecutive_failures;
    } else {
      state_.consecutive_failures = 0;
    }
    if (!state_.alarm && state_.consecutive_failures >= options_.max_consecutive_failures)
      raise_alarm(std::to_string(state_.consecutive_failures) +
                  " consecutive operations not closed in the window: the safe profile (constant " +
                  std::to_string(config_->pull_in.rated_voltage) + " V) is played until `reset`" +
                  (first_answer_pending_ ? "; the strategy " + spec_.id + " has not answered yet: these " +
                                               std::to_string(before_first_answer_) +
                                               " operations played the best theta so far, which it never shaped"
                                         : std::string()));
  }
  state_.operations = slot.operation;
}

json AdaptationWorker::operation_record(const OpSlot& slot, const OperationOutcome& outcome, const Answer& answer,
                                        const StrategyProblem& problem, const std::string& planned_by,
                                        std::int64_t t0, const Waits& waits) const {
  RecordInput in;
  in.slot = &slot;
  in.metrics = &outcome.metrics;
  in.ground_truth = slot.has_truth;
  in.problem = &problem;
  in.strategy = planned_by;
  // Handed to the strategy: a late turn's tell that fails afterwards is a PluginError, this record being gone.
  in.told = answer.turn && answer.end.told;
  in.strategy_error = answer.end.tell_error;
  in.alarm = state_.alarm;
  in.consecutive_failures = state_.consecutive_failures;
  if (pipeline_.consistency_enabled()) in.theta_inconsistent = pipeline_.consistency().state().inconsistent;
  in.R_hat_rejected = outcome.R_hat_rejected;
  in.R_hat_capture = outcome.R_hat_capture;
  in.R_hat_disputed = outcome.R_hat_disputed;
  in.chain_contradiction = outcome.chain_contradiction;
  in.time = unix_now();
  json r = make_record(in);
  r["answer_late"] = answer.turn && !answer.in_time;
  if (answer.in_time) {
    const TurnEnd& end = answer.end;
    r["strategy_us"] = end.strategy_us;
    // Where capture → the strategy's plan went, piece by piece (docs/performance.md#daemon).
    auto us = [](std::int64_t from, std::int64_t to) { return static_cast<double>(to - from) / 1e3; };
    // begin .. plan add up to capture → the strategy's plan; save ran after the answer, off that path.
    r["turn_us"] = {{"begin", us(slot.captured_ns, end.started_ns)},
                    {"wake", us(end.started_ns, end.woke_ns)},
                    {"tell", us(end.woke_ns, end.told_ns)},
                    {"best", us(end.told_ns, end.best_ns)},
                    {"ask", us(end.best_ns, end.asked_ns)},
                    {"seen", us(end.asked_ns, answer.seen_ns)},
                    {"plan", us(answer.seen_ns, next_ready_ns_)},
                    {"save", end.saved_ns > 0 ? json(us(end.asked_ns, end.saved_ns)) : json(nullptr)}};
  }
  if (answer.ready_ns > 0)
    r["compute_us"] = static_cast<double>(std::max<std::int64_t>(0, answer.ready_ns - slot.captured_ns)) / 1e3;
  r["adapt_us"] = static_cast<double>(proto::monotonic_ns() - t0 - waits.waited_ns) / 1e3;
  r["received_us"] = static_cast<double>(t0 - slot.captured_ns) / 1e3;
  // Capture → the worker's poll returned, when the capture came while it slept; null when it was still on
  // earlier work (then all of received_us is that work).
  const bool asleep = slept_ns_ <= slot.captured_ns && slot.captured_ns <= woke_ns_;
  r["woke_us"] = asleep ? json(static_cast<double>(woke_ns_ - slot.captured_ns) / 1e3) : json(nullptr);
  return r;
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
      push_state();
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

void AdaptationWorker::push_state() {
  WorkerOutput o;
  o.kind = WorkerOutput::Kind::state;
  o.operation = state_.operations;
  o.state = snapshot();
  out_.push(std::move(o));
}

void AdaptationWorker::finish_at_stop() {
  // A turn still running at the stop is waited for daemon.safety.stop_timeout, then abandoned: the plugin's
  // thread cannot be interrupted, so it is left running (and the strategy with it) until the process exits.
  // Nothing is lost: the state file holds the strategy from before that turn, which a restart asks again.
  if (!runner_.busy()) return;
  const auto stop_ns = static_cast<std::int64_t>(options_.stop_timeout * 1e9);
  if (runner_.wait_until(proto::monotonic_ns() + stop_ns)) {
    finish_turn();
    push_state();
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

void AdaptationWorker::run() {
  for (;;) {
    reclaim();
    ExecutorMessage m;
    // Commands are taken before each operation: one the supervisor sent before an operation was handed over
    // applies at that operation's boundary, not one later.
    bool did = take_commands();
    while (shared_.to_worker.pop(&m)) {
      did = true;
      if (m.kind == ExecutorMessage::Kind::driver_chain) {
        hello_chain_ = m.chain;
        use_chain(*config_);
      } else if (m.kind == ExecutorMessage::Kind::power_up_resistance) {
        if (!have_R_hat_) {
          planned_R_hat_ = plan_R_hat_ = m.R_hat;
          pipeline_.set_R_hat(m.R_hat);
          have_R_hat_ = true;
          if (!std::isfinite(pipeline_.power_up_R_hat())) pipeline_.set_power_up_R_hat(m.R_hat);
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
      push_state();
      did = true;
    }
    if (!started_ && have_R_hat_) {
      begin_turn(nullptr, nullptr);  // applies what is pending
      const double patience = std::max(kStartPatience, options_.budget);
      if (wait_for_turn(proto::monotonic_ns() + static_cast<std::int64_t>(patience * 1e9))) finish_turn();
      publish_best();
      started_ = true;
    } else if (started_ && !runner_.busy() && !next_published_) {
      begin_turn(nullptr, nullptr);  // no plan is out (a plan slot was missing): ask again
    }
    if (did) refresh_status();
    if (shared_.executor_done.load() && shared_.to_worker.empty()) break;
    pollfd p{shared_.wake_worker.fd(), POLLIN, 0};
    slept_ns_ = proto::monotonic_ns();
    const int ready = ::poll(&p, 1, 250);
    woke_ns_ = proto::monotonic_ns();
    if (ready > 0) shared_.wake_worker.drain();
  }
  finish_at_stop();
  shared_.worker_done.store(true);
  shared_.wake_supervisor.signal();
}

}  // namespace r2r::daemon
