// Cost of the `ceres` strategy's per-operation refit in closed loop: seed-1 devices under `stops` with the
// extended model (θ10), each operation planned from the strategy's ask, played on the simulated plant and told
// back, exactly as `r2r-sim run` does. The time counted is what the plugin spends in ask + tell + best per
// operation (its C table wrapped with a stopwatch, as tools/r2r-sim/run_timing.cpp does, but counting the
// thread's CPU time: on a shared machine the wall clock would count the other processes); the counters are the
// percentiles over every operation of every device, in ms. Run:
//   build/bin/r2r_ceres_bench
//   R2R_BENCH_PLUGIN_DIR=/other/build/lib/r2r/plugins build/bin/r2r_ceres_bench   # another build's plugin
// (docs/performance.md, "The ceres refit", has the recorded numbers.)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <ctime>
#include <cstdlib>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"
#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/effects.hpp"

#ifndef R2R_BENCH_PLUGIN_DIR
#error "R2R_BENCH_PLUGIN_DIR must name the plugin directory"
#endif

namespace r2r {
namespace {

// The plugin's own table and the time spent in it since the last take (one benchmark thread).
const r2r_strategy_api* g_real = nullptr;
double g_seconds = 0.0;

double thread_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Stopwatch {
  double start = thread_seconds();
  Stopwatch() = default;
  Stopwatch(const Stopwatch&) = delete;
  Stopwatch& operator=(const Stopwatch&) = delete;
  ~Stopwatch() { g_seconds += thread_seconds() - start; }
};

std::int32_t timed_ask(r2r_strategy_handle* h, double* theta, std::size_t n, r2r_error* e) {
  const Stopwatch w;
  return g_real->ask(h, theta, n, e);
}
std::int32_t timed_tell(r2r_strategy_handle* h, const r2r_observation* o, r2r_error* e) {
  const Stopwatch w;
  return g_real->tell(h, o, e);
}
std::int32_t timed_best(r2r_strategy_handle* h, double* theta, std::size_t n, double* cost, r2r_error* e) {
  const Stopwatch w;
  return g_real->best(h, theta, n, cost, e);
}

const StrategyPlugin& timed_ceres() {
  static r2r_strategy_api table{};
  static StrategyPlugin timed = [] {
    // R2R_BENCH_PLUGIN_DIR in the environment names another build's plugin directory (a 'before' to compare).
    const char* dir = std::getenv("R2R_BENCH_PLUGIN_DIR");
    const PluginLoad l = find_strategy("ceres", {dir != nullptr && *dir != '\0' ? dir : R2R_BENCH_PLUGIN_DIR});
    if (!l.ok()) throw std::runtime_error(l.error.message);
    StrategyPlugin p = *l.plugin;
    g_real = p.api;
    table = *p.api;
    table.ask = timed_ask;
    table.tell = timed_tell;
    table.best = timed_best;
    p.api = &table;
    return p;
  }();
  return timed;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double h = q * static_cast<double>(v.size() - 1);  // Hyndman–Fan type 7, as r2r-sim
  const auto lo = static_cast<std::size_t>(h);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// range(0): 0 the plant of §2 (in class), 1 the realistic bundle of §11 (plant.effects.preset: realistic),
// 2 the plant of §2 with the eddy loop ε = 0.05 (§11.1; in class for the extended model), 3 the realistic bundle
// with its chain in the model (configs/realistic.yaml's model.chain), 4 the same with a window of 4 operations per
// fit (docs/results/robustness/ceres-chain); range(1) devices (0..D−1 of seed 1); range(2) operations per device.
void BM_CeresRefit(benchmark::State& state) {
  const bool realistic = state.range(0) == 1 || state.range(0) >= 3;
  const bool chain = state.range(0) >= 3;
  const bool window = state.range(0) == 4;
  const bool eddy = state.range(0) == 2;
  const auto devices = static_cast<std::uint64_t>(state.range(1));
  const int operations = static_cast<int>(state.range(2));
  std::vector<double> per_operation;
  for (auto _ : state) {
    per_operation.clear();
    for (std::uint64_t d = 0; d < devices; ++d) {
      Config c;
      c.device.kind = DeviceSpec::Kind::seeded;
      c.device.seed = 1;
      c.device.index = d;
      c.plant.noise_seed = 1;
      c.plant.device_index = d;
      c.mapping = Mapping::stops;
      c.model.eddy = true;
      c.strategy.id = "ceres";
      if (realistic) apply_preset(EffectsPreset::realistic, &c.plant);
      if (eddy) c.plant.effects.dynamics.eddy_epsilon = 0.05;
      if (chain) {
        c.chain.current_sensor.gain = 1.01;
        c.chain.current_sensor.cutoff = 50e3;
        c.chain.driver.drop = 0.3;
      }
      if (window) c.strategy.options_yaml = "window: 4";
      const StrategyProblem p = strategy_problem(c, c.strategy, montecarlo_strategy_seed(1, d));
      StrategyCreate made = StrategyInstance::create(timed_ceres(), p);
      if (!made.ok()) throw std::runtime_error(made.error.message);
      DeviceRun run(c, c.device.resolve(), 1, d, std::move(*made.instance));
      g_seconds = 0.0;
      for (int k = 0; k < operations; ++k) {
        OperationRecord rec;
        const StrategyStatus st = run.step(&rec);
        if (!st.ok()) throw std::runtime_error(st.message);
        per_operation.push_back(g_seconds);
        g_seconds = 0.0;
      }
    }
  }
  double total = 0.0;
  for (double s : per_operation) total += s;
  state.counters["p50_ms"] = 1e3 * percentile(per_operation, 0.5);
  state.counters["p90_ms"] = 1e3 * percentile(per_operation, 0.9);
  state.counters["p99_ms"] = 1e3 * percentile(per_operation, 0.99);
  state.counters["max_ms"] = 1e3 * percentile(per_operation, 1.0);
  state.counters["mean_ms"] = per_operation.empty() ? 0.0 : 1e3 * total / static_cast<double>(per_operation.size());
  state.counters["operations"] = static_cast<double>(per_operation.size());
  state.SetLabel(std::string(realistic ? "realistic bundle" : eddy ? "eddy 0.05" : "plant of §2") +
                 (chain ? " + chain" : "") + (window ? ", window 4" : "") + ", theta10, stops, " +
                 std::to_string(devices) + " devices x " + std::to_string(operations) + " operations");
}
BENCHMARK(BM_CeresRefit)
    ->Args({0, 20, 30})
    ->Args({0, 20, 1})  // operation 1 alone: the fit from θ_nom (four stages)
    ->Args({2, 5, 30})
    ->Args({1, 5, 30})
    ->Args({3, 5, 30})
    ->Args({4, 5, 30})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace r2r
