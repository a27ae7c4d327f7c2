// The held-segment check (`model_unexplained`, docs/strategies.md "Model adequacy") on a config's plant: devices
// 0..N-1 of the config's Monte Carlo seed, K operations each of the config's strategy (its `strategy` section),
// exactly as the Monte Carlo runs a device, with `adequacy.held` on. Prints per device v_c (% of its own 30 V
// v_c), NRMSE_z (%), J/J_noise and the J alarm at K, the held check's median F and whether (and since when) it was
// raised, then the cell's medians and counts. Used for docs/results/robustness/held-check.md:
//   build/bin/r2r_held_cells CONFIG N K [label]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"
#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/device_simulation.hpp"

#ifndef R2R_BENCH_PLUGIN_DIR
#error "R2R_BENCH_PLUGIN_DIR must name the plugin directory"
#endif

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace r2r;
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s CONFIG N K [label]\n", argv[0]);
    return 2;
  }
  ConfigLoad load = load_config_file(argv[1]);
  if (!load.ok()) {
    std::fprintf(stderr, "%s: %s\n", argv[1], load.message().c_str());
    return 2;
  }
  Config config = load.config;
  config.adequacy.held = true;
  const int devices = std::atoi(argv[2]), operations = std::atoi(argv[3]);
  const std::string label = argc > 4 ? argv[4] : argv[1];
  const char* dir = std::getenv("R2R_BENCH_PLUGIN_DIR");
  const PluginLoad plugin = find_strategy(config.strategy.id, {dir != nullptr ? dir : R2R_BENCH_PLUGIN_DIR});
  if (!plugin.ok()) {
    std::fprintf(stderr, "%s\n", plugin.error.message.c_str());
    return 2;
  }
  const std::uint64_t seed = config.device.seed;
  std::vector<double> v_c, nrmse, ratio, F;
  int raised = 0, j_alarm = 0;
  for (int d = 0; d < devices; ++d) {
    const auto index = static_cast<std::uint64_t>(d);
    const Rho rho = montecarlo_device(config, seed, index);
    StrategyCreate made = StrategyInstance::create(
        *plugin.plugin, strategy_problem(config, config.strategy, montecarlo_strategy_seed(seed, index)));
    if (!made.ok()) {
      std::fprintf(stderr, "device %d: %s\n", d, made.error.message.c_str());
      return 1;
    }
    DeviceRun run(config, rho, seed, index, std::move(*made.instance));
    OperationRecord rec;
    std::int64_t first = 0;
    int ops_raised = 0;
    for (int k = 0; k < operations; ++k) {
      const StrategyStatus st = run.step(&rec);
      if (!st.ok()) {
        std::fprintf(stderr, "device %d, operation %d: %s\n", d, k + 1, st.message.c_str());
        return 1;
      }
      const HeldAdequacyState& h = run.pipeline().held_adequacy().state();
      if (h.unexplained) {
        ++ops_raised;
        if (first == 0) first = h.since;
      }
    }
    const HeldAdequacyState& h = run.pipeline().held_adequacy().state();
    const AdequacyState& a = run.pipeline().adequacy().state();
    const double share = rec.metrics.v_c / uncontrolled_v_c(config, rho);
    v_c.push_back(100 * share), nrmse.push_back(100 * rec.metrics.nrmse_z), ratio.push_back(a.ratio);
    F.push_back(h.F_median);
    raised += h.unexplained ? 1 : 0, j_alarm += a.inadequate ? 1 : 0;
    std::printf("%s device %d: v_c %.2f %%, NRMSE_z %.3f %%, J/J_noise %.3g%s, held F %.3g, unexplained %s (%d ops "
                "from %lld), closed samples %d\n",
                label.c_str(), d, 100 * share, 100 * rec.metrics.nrmse_z, a.ratio, a.inadequate ? " (raised)" : "",
                h.F_median, h.unexplained ? h.evidence : "no", ops_raised, static_cast<long long>(first),
                h.last.samples_closed);
  }
  std::printf("| %s | %d | %d | %.3g | %.3g | %.3g | %d/%d | %.3g | %d/%d |\n", label.c_str(), devices, operations,
              median(v_c), median(nrmse), median(ratio), j_alarm, devices, median(F), raised, devices);
  return 0;
}
