// Cost of the per-operation pieces: one profile + prediction, the analytic sensitivity, one simulated operation
// with each integrator. Run: build/bin/r2r_bench (see docs/performance.md for recorded numbers).
#include <benchmark/benchmark.h>

#include "r2r/control/flat_controller.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

void BM_ProfileAndPrediction(benchmark::State& state) {
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile p;
  const Theta th = theta_of(Rho::nominal());
  for (auto _ : state) {
    benchmark::DoNotOptimize(fc.compute(th, &p));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ProfileAndPrediction);

void BM_Sensitivity(benchmark::State& state) {
  FlatController fc(Timeline{}, SupplyLimits{});
  Eigen::MatrixXd S;
  const Theta th = theta_of(Rho::nominal());
  for (auto _ : state) {
    benchmark::DoNotOptimize(fc.sensitivity(th, &S));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Sensitivity);

// One operation of a random device (paper mapping, nominal model): plant + metrics.
void BM_SimulatedOperation(benchmark::State& state) {
  SimOptions so;
  so.integrator = state.range(0) == 0 ? Integrator::fast : Integrator::cvode;
  so.substeps = static_cast<int>(state.range(1));
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile p;
  fc.compute(theta_of(Rho::nominal()), &p);
  const Rho rho = device_rho(1, 0);
  SimulatedRelay plant(rho, Timeline{}, PullIn{}, so);
  Capture c;
  std::int64_t op = 0;
  for (auto _ : state) {
    plant.execute(p.u, ++op, &c);
    benchmark::DoNotOptimize(compute_metrics(Timeline{}, rho, so.contact, p, c, plant.trace()));
  }
  state.SetLabel(std::string(to_string(so.integrator)) + (so.integrator == Integrator::fast ? " substeps=" + std::to_string(so.substeps) : ""));
}
BENCHMARK(BM_SimulatedOperation)->Args({0, 1})->Args({0, 2})->Args({0, 4})->Args({1, 0})->Unit(benchmark::kMicrosecond);

// The same operation on the realistic plant of §11 (plant.effects.preset: realistic) on the RK4 plant: what the
// effects cost per operation (drift keyed by the operation number, so R_k moves along the path).
void BM_RealisticOperation(benchmark::State& state) {
  SimOptions so;
  apply_preset(EffectsPreset::realistic, &so);
  so.noise_seed = 1;
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile p;
  fc.compute(theta_of(Rho::nominal()), &p);
  const Rho rho = device_rho(1, 0);
  SimulatedRelay plant(rho, Timeline{}, PullIn{}, so);
  Capture c;
  std::int64_t op = 0;
  for (auto _ : state) {
    plant.execute(p.u, ++op, &c);
    benchmark::DoNotOptimize(compute_metrics(Timeline{}, rho, so.contact, p, c, plant.trace()));
  }
  state.SetLabel("fast substeps=1, " + effects_text(so));
}
BENCHMARK(BM_RealisticOperation)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace r2r
