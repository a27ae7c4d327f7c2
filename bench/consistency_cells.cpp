// The consistency verdict (`theta_inconsistent`, docs/strategies.md "Model adequacy") on a config's plant:
// devices 0..N-1 of the config's Monte Carlo seed, K operations each of the config's strategy (its `strategy`
// section), exactly as the Monte Carlo runs a device, with `adequacy.consistency` on; optionally through the
// test plants' own stages (tests/support/out_of_class_plants.hpp: a two-pole driver, a ringing sensor, a
// saturating sensor), which the product's simulator does not offer. Prints per device v_c (% of its own 30 V v_c),
// NRMSE_z (%), J/J_noise and the J alarm at K, the verdict, the medians of θ̂'s deviation from the held-open model
// and the largest share of its allowance; then the cell's medians and counts. Used for
// docs/results/robustness/consistency.md:
//   build/bin/r2r_consistency_cells CONFIG N K [label] [--poles TAU1,TAU2] [--ring F0,ZETA] [--saturate BETA]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "r2r/adapt/strategy_instance.hpp"
#include "r2r/config/config.hpp"
#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "support/out_of_class_plants.hpp"

#ifndef R2R_BENCH_PLUGIN_DIR
#error "R2R_BENCH_PLUGIN_DIR must name the plugin directory"
#endif

namespace {

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

bool pair_of(const char* text, double* a, double* b) { return std::sscanf(text, "%lf,%lf", a, b) == 2; }

}  // namespace

int main(int argc, char** argv) {
  using namespace r2r;
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s CONFIG N K [label] [--poles TAU1,TAU2] [--ring F0,ZETA] [--saturate BETA]\n",
                 argv[0]);
    return 2;
  }
  ConfigLoad load = load_config_file(argv[1]);
  if (!load.ok()) {
    std::fprintf(stderr, "%s: %s\n", argv[1], load.message().c_str());
    return 2;
  }
  Config config = load.config;
  config.adequacy.consistency = true;
  const int devices = std::atoi(argv[2]), operations = std::atoi(argv[3]);
  std::string label = argv[1];
  testing::OutOfClass fx;
  for (int a = 4; a < argc; ++a) {
    const bool more = a + 1 < argc;
    if (std::strcmp(argv[a], "--poles") == 0 && more && pair_of(argv[a + 1], &fx.driver_tau1, &fx.driver_tau2)) {
      ++a;
    } else if (std::strcmp(argv[a], "--ring") == 0 && more && pair_of(argv[a + 1], &fx.sensor_f0, &fx.sensor_zeta)) {
      ++a;
    } else if (std::strcmp(argv[a], "--saturate") == 0 && more) {
      fx.sensor_beta = std::atof(argv[++a]);
    } else if (argv[a][0] != '-') {
      label = argv[a];
    } else {
      std::fprintf(stderr, "%s: unknown or incomplete option %s\n", argv[0], argv[a]);
      return 2;
    }
  }
  const char* dir = std::getenv("R2R_BENCH_PLUGIN_DIR");
  const PluginLoad plugin = find_strategy(config.strategy.id, {dir != nullptr ? dir : R2R_BENCH_PLUGIN_DIR});
  if (!plugin.ok()) {
    std::fprintf(stderr, "%s\n", plugin.error.message.c_str());
    return 2;
  }
  const std::uint64_t seed = config.device.seed;
  std::vector<double> v_c, nrmse, ratio, excess;
  std::array<std::vector<double>, 4> dev;
  int raised = 0, j_alarm = 0, converged = 0;
  for (int d = 0; d < devices; ++d) {
    const auto index = static_cast<std::uint64_t>(d);
    const Rho rho = montecarlo_device(config, seed, index);
    StrategyCreate made = StrategyInstance::create(
        *plugin.plugin, strategy_problem(config, config.strategy, montecarlo_strategy_seed(seed, index)));
    if (!made.ok()) {
      std::fprintf(stderr, "device %d: %s\n", d, made.error.message.c_str());
      return 1;
    }
    testing::OutOfClassRun run(std::make_unique<DeviceRun>(config, rho, seed, index, std::move(*made.instance)), fx,
                               config.timeline.f_s);
    OperationRecord rec;
    std::int64_t first = 0;
    int ops_raised = 0;
    double most = 0.0;  // the largest share of the allowance over the last 50 operations
    for (int k = 0; k < operations; ++k) {
      const StrategyStatus st = run.step(&rec);
      if (!st.ok()) {
        std::fprintf(stderr, "device %d, operation %d: %s\n", d, k + 1, st.message.c_str());
        return 1;
      }
      const ConsistencyState& c = run.run().pipeline().consistency().state();
      if (c.inconsistent) {
        ++ops_raised;
        if (first == 0) first = c.since;
      }
      if (k >= operations - 50 && std::isfinite(c.excess)) most = std::max(most, c.excess);
    }
    const ConsistencyState& c = run.run().pipeline().consistency().state();
    const AdequacyState& a = run.run().pipeline().adequacy().state();
    const double share = rec.metrics.v_c / uncontrolled_v_c(config, rho);
    v_c.push_back(100 * share), nrmse.push_back(100 * rec.metrics.nrmse_z), ratio.push_back(a.ratio);
    excess.push_back(c.excess);
    for (std::size_t j = 0; j < 4; ++j) dev[j].push_back(100 * std::abs(c.deviation[j]));
    raised += c.inconsistent ? 1 : 0, j_alarm += a.inadequate ? 1 : 0, converged += c.converged ? 1 : 0;
    std::printf("%s device %d: v_c %.2f %%, NRMSE_z %.3f %%, J/J_noise %.3g%s%s, theta_inconsistent %s (%d ops from "
                "%lld), dev5 %+.2f %% dev6 %+.2f %% dev8 %+.2f %% dev10 %+.3g S (allowed %.2f/%.2f/%.2f %%, %.3g S), "
                "excess %.3g (max over the last 50: %.3g, worst theta%d), trusted %d\n",
                label.c_str(), d, 100 * share, 100 * rec.metrics.nrmse_z, a.ratio, a.inadequate ? " (raised)" : "",
                c.converged ? "" : " (not converged)", c.inconsistent ? "yes" : "no", ops_raised,
                static_cast<long long>(first), 100 * c.deviation[0], 100 * c.deviation[1], 100 * c.deviation[2],
                c.deviation[3], 100 * c.allowed[0], 100 * c.allowed[1], 100 * c.allowed[2], c.allowed[3], c.excess,
                most, c.worst, run.run().pipeline().reading_model().trusted() ? 1 : 0);
    std::fflush(stdout);
  }
  std::printf("| %s | %d | %d | %.3g | %.3g | %.3g | %d/%d | %d/%d | %.3g / %.3g / %.3g | %.3g | %d/%d |\n",
              label.c_str(), devices, operations, median(v_c), median(nrmse), median(ratio), j_alarm, devices, converged,
              devices, median(dev[0]), median(dev[1]), median(dev[2]), median(excess), raised, devices);
  return 0;
}
