// The tests' way of running a strategy on a Monte Carlo device: exactly what `r2r-sim run` does (DeviceRun on
// device i of seed S, the config's problem, the Monte Carlo's strategy seed), in process, on the plugins built
// into R2R_TEST_PLUGIN_DIR.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"
#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "r2r/model/device.hpp"

#ifndef R2R_TEST_PLUGIN_DIR
#error "R2R_TEST_PLUGIN_DIR must name the plugin directory"
#endif

namespace r2r::test {

inline constexpr std::uint64_t kSeed = 1;  // the seed of the devices the acceptance tests use

// The case study's defaults (configs/nominal.yaml) on device `index` of seed kSeed, under `mapping`.
inline Config device_config(std::uint64_t index, Mapping mapping, const std::string& strategy,
                            const std::string& options = "") {
  Config c;
  c.device.kind = DeviceSpec::Kind::seeded;
  c.device.seed = kSeed;
  c.device.index = index;
  c.plant.noise_seed = kSeed;
  c.plant.device_index = index;
  c.mapping = mapping;
  c.strategy.id = strategy;
  c.strategy.options_yaml = options;
  return c;
}

inline const StrategyPlugin& plugin(const std::string& id) {
  static std::vector<StrategyPlugin> loaded;
  for (const StrategyPlugin& p : loaded)
    if (p.id == id) return p;
  const PluginLoad l = find_strategy(id, {R2R_TEST_PLUGIN_DIR});
  if (!l.ok()) throw std::runtime_error(l.error.message);
  loaded.push_back(*l.plugin);
  return loaded.back();
}

inline StrategyInstance make_strategy(const Config& c) {
  const StrategyProblem p = strategy_problem(c, c.strategy, montecarlo_strategy_seed(c.device.seed, c.device.index));
  StrategyCreate made = StrategyInstance::create(plugin(c.strategy.id), p);
  if (!made.ok()) throw std::runtime_error(made.error.message);
  return std::move(*made.instance);
}

inline std::unique_ptr<DeviceRun> device_run(const Config& c, StrategyInstance s) {
  return std::make_unique<DeviceRun>(c, c.device.resolve(), c.plant.noise_seed, c.plant.device_index, std::move(s));
}

// K operations of the config's strategy on its device.
inline std::vector<OperationRecord> run_device(const Config& c, int operations) {
  std::unique_ptr<DeviceRun> run = device_run(c, make_strategy(c));
  std::vector<OperationRecord> records(static_cast<std::size_t>(operations));
  for (OperationRecord& r : records) {
    const StrategyStatus st = run->step(&r);
    EXPECT_TRUE(st.ok()) << st.message;
  }
  return records;
}

// NaN (no impact, not closed) ranks as +∞, as in the case study's percentiles.
inline double ranked(double x) { return std::isnan(x) ? std::numeric_limits<double>::infinity() : x; }

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The median of a metric over the last `count` records.
template <class F>
double tail_median(const std::vector<OperationRecord>& records, std::size_t count, F metric) {
  std::vector<double> v;
  for (std::size_t k = records.size() - std::min(count, records.size()); k < records.size(); ++k)
    v.push_back(ranked(metric(records[k])));
  return median(v);
}

inline double J_of(const OperationRecord& r) { return r.metrics.J; }
inline double nrmse_of(const OperationRecord& r) { return r.metrics.nrmse_z; }

}  // namespace r2r::test
