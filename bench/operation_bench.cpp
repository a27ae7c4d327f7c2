// Cost of the per-operation pieces: one profile + prediction, the analytic sensitivity, one simulated operation
// with each integrator. Run: build/bin/r2r_bench (see docs/performance.md for recorded numbers).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <span>
#include <vector>

#include "r2r/control/flat_controller.hpp"
#include "r2r/control/measurement_chain.hpp"
#include "r2r/experiment/capture_resistance.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/identify/reading_model.hpp"
#include "r2r/identify/sensor_offset.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/relay_batch.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

// FlatController::compute at the nominal θ (range(0) = 0: §3's model) or with the extended model's eddy loop
// (1: θ10 = ε/R, ε = 0.05): what r2rd spends between a capture and the next profile besides the strategy.
void BM_ProfileAndPrediction(benchmark::State& state) {
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile p;
  Theta th = theta_of(Rho::nominal());
  if (state.range(0) == 1) th(Theta::kEddy) = 0.05 / th(7);
  for (auto _ : state) {
    benchmark::DoNotOptimize(fc.compute(th, &p));
    benchmark::ClobberMemory();
  }
  state.SetLabel(state.range(0) == 0 ? "theta10 = 0" : "theta10 = 0.05/R");
}
BENCHMARK(BM_ProfileAndPrediction)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// One refit of the armature reading's model (identify/reading_model.hpp) from a landing operation of the nominal
// device: what r2rd adds per operation after the metrics. range(0) = 0: a quiet sensor; 1: 1 mA of white noise
// and a 12-bit ADC (a second pass with the priors).
void BM_ReadingModelRefit(benchmark::State& state) {
  const Timeline tl;
  const Rho rho = Rho::nominal();
  FlatController fc(tl, SupplyLimits{});
  Profile p;
  fc.compute(theta_of(rho), &p);
  SimOptions o;
  if (state.range(0) == 1) o.sensor.current_sigma = 1e-3, o.sensor.adc = true;
  PullIn pull_in;
  pull_in.max_duration = 0.0;
  SimulatedRelay plant(rho, tl, pull_in, o);
  Capture c;
  plant.execute(p.u, 1, &c);
  ReadingModel m(theta_of(rho));
  for (auto _ : state) benchmark::DoNotOptimize(m.identify(p.u, c.i, c.R_hat, tl.f_s));
  state.SetLabel(state.range(0) == 0 ? "quiet sensor" : "1 mA + 12-bit ADC");
}
BENCHMARK(BM_ReadingModelRefit)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// The measurement chain in the model (control/measurement_chain.hpp) on one profile of the nominal device: what
// OperationCycle adds to every plan with every stage configured (a second-order filter, a fractional delay,
// gain, offset; the driver's gain, drop and lag pre-compensated).
void BM_MeasurementChain(benchmark::State& state) {
  const Timeline tl;
  FlatController fc(tl, SupplyLimits{});
  Profile p;
  fc.compute(theta_of(Rho::nominal()), &p);
  MeasurementChainOptions o;
  o.current_sensor = {1.01, 2e-3, 20e3, 2, 0.7071067811865476, 1.5};
  o.driver = {0.98, 0.5, 5e-6};
  const MeasurementChain chain(o, tl, SupplyLimits{});
  std::vector<double> y(p.y2_hat.size()), command(p.u.size());
  for (auto _ : state) {
    std::copy(p.y2_hat.begin(), p.y2_hat.end(), y.begin());
    benchmark::DoNotOptimize(chain.precompensate(p.u, p.y2_hat, command));
    chain.sense(y);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_MeasurementChain)->Unit(benchmark::kMicrosecond);

// The sensor offset's identification (identify/sensor_offset.hpp): one operation's update, the pipeline's stage 7.
void BM_SensorOffsetObserve(benchmark::State& state) {
  std::vector<double> i(800, 2e-3);
  SensorOffsetEstimate e;
  for (auto _ : state) {
    i[0] += 1e-9;
    benchmark::DoNotOptimize(e.observe(i, 0.0));
    benchmark::DoNotOptimize(e.uncertainty());
  }
}
BENCHMARK(BM_SensorOffsetObserve);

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

// Eight devices' operations played one relay at a time (range(0) = 0) or in the lanes of RelayBatch (1: SSE2
// vectors, 2: AVX2 where the CPU has it), the same profiles: range(1) = 0, each device's own θ (a converged Monte Carlo: soft landings in the window); 1, the
// nominal model (most devices need the pull-in, which runs per lane). Time per iteration = 8 operations.
void BM_PlantLanes(benchmark::State& state) {
  constexpr int kDevices = RelayBatch::kLanes;
  const bool lanes = state.range(0) >= 1;
  const RelayBatch::Simd width = state.range(0) == 2 ? RelayBatch::Simd::avx2 : RelayBatch::Simd::sse2;
  if (lanes && !RelayBatch::available(width)) {
    state.SkipWithError("this CPU has no AVX2");
    return;
  }
  FlatController fc(Timeline{}, SupplyLimits{});
  std::vector<std::unique_ptr<SimulatedRelay>> relays;
  std::vector<Profile> profiles(kDevices);
  std::vector<Capture> captures(kDevices);
  std::vector<SimulatedRelay*> ptr;
  std::vector<std::span<const double>> u;
  std::vector<Capture*> out;
  for (int d = 0; d < kDevices; ++d) {
    const Rho rho = device_rho(1, static_cast<std::uint64_t>(d));
    relays.push_back(std::make_unique<SimulatedRelay>(rho, Timeline{}, PullIn{}, SimOptions{}));
    fc.compute(state.range(1) == 0 ? theta_of(rho) : theta_of(Rho::nominal()), &profiles[static_cast<std::size_t>(d)]);
    ptr.push_back(relays.back().get());
    u.push_back(profiles[static_cast<std::size_t>(d)].u);
    out.push_back(&captures[static_cast<std::size_t>(d)]);
  }
  std::vector<std::int64_t> ops(kDevices, 0);
  std::vector<PlantFault> faults(kDevices);
  for (auto _ : state) {
    for (auto& k : ops) ++k;
    if (lanes) {
      RelayBatch::execute(ptr, u, ops, out, faults, nullptr, width);
    } else {
      for (int d = 0; d < kDevices; ++d) {
        const auto s = static_cast<std::size_t>(d);
        faults[s] = ptr[s]->execute(u[s], ops[s], out[s]);
      }
    }
    benchmark::DoNotOptimize(captures.data());
  }
  state.SetItemsProcessed(state.iterations() * kDevices);
  state.SetLabel((lanes ? std::string("lanes, ") + RelayBatch::name(width) : std::string("one at a time")) +
                 (state.range(1) == 0 ? ", own θ" : ", nominal θ"));
}
BENCHMARK(BM_PlantLanes)
    ->ArgsProduct({{0, 1, 2}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);

// The pipeline's cross-check of a driver's R̂ (experiment/capture_resistance.hpp), on r2rd's capture → profile
// path before the next plan: an 800-sample window whose 1 ms hold is still settling (τ = 1.6 ms).
void BM_CaptureResistance(benchmark::State& state) {
  std::vector<double> u(800, 12.0), i(800, 0.2);
  for (int k = 700; k < 800; ++k) {
    u[k] = 6.0;
    i[k] = 0.12 + 0.0084 * std::exp(-(k - 700) / 160.0);
  }
  for (auto _ : state) {
    const CaptureResistance c = capture_resistance(u, i, 100e3);
    benchmark::DoNotOptimize(c.R);
  }
}
BENCHMARK(BM_CaptureResistance)->Unit(benchmark::kNanosecond);

}  // namespace
}  // namespace r2r
