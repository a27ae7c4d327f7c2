#include "r2r/experiment/device_run.hpp"

#include <cmath>

namespace r2r {

namespace {

SimOptions keyed(SimOptions so, const Config& config, std::uint64_t seed, std::uint64_t index) {
  so.noise_seed = seed;
  so.device_index = index;
  so.supply = config.supply;  // the driver stage clips to the config's rails
  return so;
}

PipelineOptions pipeline_options(const Config& config, const StrategyInstance& strategy) {
  PipelineOptions o;
  o.timeline = config.timeline;
  o.contact = config.plant.contact;
  // The model-adequacy alarm on this plant's configured sensor noise (§11), as r2rd runs it.
  o.adequacy = config.adequacy_for_simulator();
  // `reading: identified`: r2rd's reading (the model identified from the held-open segments, never the
  // strategy's θ̂), at the cost of one refit of that model per operation (docs/performance.md).
  o.identified_reading = config.reading == ReadingSource::identified;
  o.nominal = strategy_problem(config, config.strategy, 0).theta_nominal;
  o.chain = config.chain;
  // The consistency verdict (adequacy.consistency) on the strategy's adapted components; R2R-DM's θ̂ is chosen
  // for v_c and is no model of the current, so it does not apply there.
  o.adapted = strategy.problem().adapted_or_default();
  o.theta_models_current = theta_models_current(strategy.plugin().id);
  return o;
}

// The strategy is told at once; its status is end_step's.
struct TellNow final : PipelineHost {
  StrategyInstance* strategy = nullptr;
  StrategyStatus status;
  void tell(const OperationOutcome& outcome) override { status = strategy->tell(outcome.observation); }
};

}  // namespace

DeviceRun::DeviceRun(const Config& config, const Rho& rho, std::uint64_t noise_seed, std::uint64_t device_index,
                     StrategyInstance strategy)
    : config_(config),
      plant_(rho, config.timeline, config.pull_in, keyed(config.plant, config, noise_seed, device_index)),
      strategy_(std::move(strategy)),
      cycle_(config.timeline, config.supply, config.chain, config.actuation),
      pipeline_(pipeline_options(config, strategy_), std::nan(""), std::nan("")) {
  const double R_hat = plant_.power_up_resistance();
  pipeline_.set_R_hat(R_hat);
  pipeline_.set_power_up_R_hat(R_hat);
  planned_.profile.resize(config.timeline.samples());
  capture_.i.resize(static_cast<std::size_t>(config.timeline.samples()));
}

StrategyStatus DeviceRun::step(OperationRecord* record) {
  const StrategyStatus ask = begin_step();
  return end_step(ask, play(), record);
}

StrategyStatus DeviceRun::begin_step() {
  ++k_;
  return cycle_.plan(strategy_, pipeline_.R_hat(), k_, &planned_);
}

PlantFault DeviceRun::play() {
  return actuate(plant_, config_.actuation, planned_.profile, planned_.used(7), k_, &capture_);
}

StrategyStatus DeviceRun::end_step(const StrategyStatus& ask, const PlantFault& fault, OperationRecord* record) {
  if (!fault.ok) return {R2R_ERR_INTERNAL, "plant: " + fault.reason};
  CapturedOperation op;
  op.planned = &planned_;
  op.capture = &capture_;
  op.truth = &plant_.trace();
  op.truth_rho = &plant_.rho();
  TellNow host;
  host.strategy = &strategy_;
  const OperationOutcome& out = pipeline_.process(op, host);
  record->k = k_;
  record->metrics = out.metrics;
  record->theta_used = planned_.used;
  record->theta_asked = planned_.asked;
  record->fallback = planned_.fallback;
  record->asked_feasible = planned_.asked_feasible;
  record->asked_in_bounds = planned_.asked_in_bounds;
  return ask.ok() ? host.status : ask;
}

StrategyProblem strategy_problem(const Config& config, const StrategySpec& spec, std::uint64_t seed) {
  StrategyProblem p;
  Rho nominal = Rho::nominal();
  nominal.z_min = config.device.resolve().z_min;
  nominal.z_max = config.device.resolve().z_max;
  p.theta_nominal = theta_of(nominal);
  p.theta_nominal(Theta::kEddy) = config.model.theta10_nominal;
  p.mapping = config.mapping;
  p.eddy = config.model.eddy;
  p.adapted = spec.adapted.empty() ? default_adapted(config.mapping, config.model.eddy) : spec.adapted;
  // θ10 is searched in units of its scale with its own bounds and step (§11); every other component on θ̂/θ_nom.
  for (int j : p.adapted) {
    const bool eddy = j == Theta::kEddy;
    p.lower.push_back(eddy ? config.model.theta10_lower : spec.bound_lower);
    p.upper.push_back(eddy ? config.model.theta10_upper : spec.bound_upper);
  }
  p.initial_step = spec.initial_step;
  p.theta10_scale = config.model.theta10_scale;
  p.theta10_step = config.model.theta10_step;
  p.seed = seed;
  p.options_yaml = spec.options_yaml;
  p.timeline = config.timeline;
  p.supply = config.supply;
  p.z_min = nominal.z_min;
  p.z_max = nominal.z_max;
  p.sensor = config.chain.current_sensor;
  return p;
}

}  // namespace r2r
