// A strategy adapting on one simulated device, operation after operation (§7): the runner behind
// `r2r-sim run` and each device of the Monte Carlo.
#pragma once

#include <cstdint>
#include <memory>

#include "r2r/config/config.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/experiment/operation_pipeline.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {

// What one performed operation was: §9's per-operation record.
struct OperationRecord {
  std::int64_t k = 0;          // 1-based operation
  OperationMetrics metrics;    // of the operation actually performed
  Theta theta_used;
  Theta theta_asked;
  bool fallback = false;
  bool asked_feasible = true;
  bool asked_in_bounds = true;
};

class DeviceRun {
 public:
  // `config` gives timeline, supply, pull-in and plant options; the device is `rho` with noise streams keyed by
  // (noise_seed, device_index). The strategy is created by the caller from the same config.
  DeviceRun(const Config& config, const Rho& rho, std::uint64_t noise_seed, std::uint64_t device_index,
            StrategyInstance strategy);
  DeviceRun(const DeviceRun&) = delete;
  DeviceRun& operator=(const DeviceRun&) = delete;

  // Performs the next operation. A strategy error (ask or tell) is returned after the operation is recorded.
  StrategyStatus step(OperationRecord* record);

  // step() in pieces, for a host that plays several devices' plants at once (simulate_devices): begin_step() plans
  // the next operation (its ask status is end_step's `ask`); the host plays last_planned().profile on plant()
  // as operation operation() into capture(), or calls play() to do it alone; end_step() runs the capture
  // through the operation pipeline (read, tell, R̂, metrics, adequacy, verdicts) and fills the record.
  StrategyStatus begin_step();
  PlantFault play();
  StrategyStatus end_step(const StrategyStatus& ask, const PlantFault& fault, OperationRecord* record);
  SimulatedRelay& plant() { return plant_; }
  Capture* capture() { return &capture_; }
  std::int64_t operation() const { return k_; }
  // Whether the plant plays the profile as a voltage (what RelayBatch lanes do); flux actuation plays alone.
  bool voltage_actuation() const { return config_.actuation == Actuation::voltage; }

  const SimTrace& last_trace() const { return plant_.trace(); }
  const PlannedOperation& last_planned() const { return planned_; }
  const Capture& last_capture() const { return capture_; }
  // What the pipeline found of the last operation: its armature reading (what its strategy was told), metrics,
  // adequacy verdict and record flags.
  const OperationOutcome& last_outcome() const { return pipeline_.last(); }
  const ClosedDetection& last_closed() const { return pipeline_.last().closed; }
  StrategyInstance& strategy() { return strategy_; }
  const Rho& rho() const { return plant_.rho(); }
  double R_hat() const { return pipeline_.R_hat(); }
  // The pipeline's monitors (adequacy, consistency) and identification so far (the reading model, the sensor
  // offset), as the next operation sees them.
  const OperationPipeline& pipeline() const { return pipeline_; }

 private:
  Config config_;
  SimulatedRelay plant_;
  StrategyInstance strategy_;
  OperationCycle cycle_;
  OperationPipeline pipeline_;
  PlannedOperation planned_;
  Capture capture_;
  std::int64_t k_ = 0;
};

// The problem a strategy gets from a config (θ_nom of the nominal device, mapping, adapted set, bounds, step,
// seed, options, geometry).
StrategyProblem strategy_problem(const Config& config, const StrategySpec& spec, std::uint64_t seed);

}  // namespace r2r
