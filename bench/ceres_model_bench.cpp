// The pieces of one `ceres` fit iteration: one simulation of the model (the residual) and one Jacobian, by the
// dual-number integration (`jacobian: tangent`) or by central differences (2p simulations), for the extended
// model's p = 9 components on an operation of seed-1 device 0 played at its own θ (the armature lands). Run:
//   build/bin/r2r_ceres_model_bench
#include <benchmark/benchmark.h>

#include <vector>

#include "current_fit.hpp"
#include "model_jacobian.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

struct Case {
  plugins::FitModel model;
  plugins::FitData data;
  std::vector<double> x;
};

// stops with θ10: θ1..θ6, θ8, θ9, θ10 free, at the device's own x.
Case make_case() {
  Case c;
  plugins::FitModel& m = c.model;
  m.theta_nominal = theta_of(Rho::nominal());
  for (int j = 1; j <= 9; ++j) m.scale(j) = m.theta_nominal(j);
  m.scale(Theta::kEddy) = 1e-3;
  m.free = {1, 2, 3, 4, 5, 6, 8, 9, 10};
  m.lower.assign(9, 0.5);
  m.upper.assign(9, 2.0);
  m.lower[8] = 0.0;
  m.upper[8] = 4.0;
  const Rho rho = device_rho(1, 0);
  Theta th = theta_of(rho);
  th(Theta::kEddy) = 0.05 / rho.R;
  Profile p;
  FlatController(Timeline{}, SupplyLimits{}).compute(th, &p);
  SimOptions o;
  o.effects.dynamics.eddy_epsilon = 0.05;
  SimulatedRelay plant(rho, Timeline{}, PullIn{}, o);
  Capture cap;
  plant.execute(p.u, 1, &cap);
  c.data = {p.u, cap.i, cap.R_hat};
  for (int j : m.free) c.x.push_back(th(j) / m.scale(j));
  return c;
}

void BM_ModelCurrent(benchmark::State& state) {
  const Case c = make_case();
  std::vector<double> i;
  for (auto _ : state) benchmark::DoNotOptimize(plugins::model_current(c.model, c.x, c.data, 1, &i));
}
BENCHMARK(BM_ModelCurrent)->Unit(benchmark::kMicrosecond);

void BM_ModelJacobianTangent(benchmark::State& state) {
  const Case c = make_case();
  const int N = static_cast<int>(c.data.u.size());
  std::vector<double> J(static_cast<std::size_t>(N) * c.x.size());
  for (auto _ : state) benchmark::DoNotOptimize(plugins::model_jacobian(c.model, c.x, c.data, N, 1, J.data()));
}
BENCHMARK(BM_ModelJacobianTangent)->Unit(benchmark::kMicrosecond);

// What central differences cost per Jacobian: 2p simulations.
void BM_ModelJacobianCentral(benchmark::State& state) {
  const Case c = make_case();
  std::vector<double> i;
  for (auto _ : state)
    for (std::size_t j = 0; j < 2 * c.x.size(); ++j) {
      std::vector<double> x = c.x;
      x[j / 2] *= j % 2 == 0 ? 1.0 + 1e-6 : 1.0 - 1e-6;
      benchmark::DoNotOptimize(plugins::model_current(c.model, x, c.data, 1, &i));
    }
}
BENCHMARK(BM_ModelJacobianCentral)->Unit(benchmark::kMicrosecond);

// One call of the fit from θ_nom (the first fit of a run, four stages) on that operation with an iteration budget
// of range(0) (0: none): what a turn with iterations_per_operation costs; the counter is the iterations spent.
void BM_FitFromNominal(benchmark::State& state) {
  const Case c = make_case();
  const std::vector<plugins::FitData> window{c.data};
  const std::vector<double> start(c.x.size(), 1.0);
  plugins::FitLimits limits;
  limits.iterations = static_cast<int>(state.range(0));
  int iterations = 0;
  for (auto _ : state) {
    const plugins::FitResult r = plugins::fit_current(c.model, plugins::FitSettings{}, window, start, 0.0, limits);
    iterations = r.iterations;
    benchmark::DoNotOptimize(r.x.data());
  }
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_FitFromNominal)->Arg(0)->Arg(20)->Arg(10)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace r2r
