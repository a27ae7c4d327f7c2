// What r2r identifies from the current alone, against the simulated plant's truth, cell by cell of a robustness
// sweep (docs/results/identification.md). Every device of a cell runs its strategy for K operations through the
// operation pipeline, as `r2r-sim robustness` runs it (the armature reading's model identified, the sensor offset
// from the samples before current flows, R̂ from the hold); after operation K each identified quantity is set
// against the plant's own of that operation, and the table gives p10/p50/p90 across devices (Hyndman–Fan type 7,
// NaN ranked as +∞: experiment/percentiles.hpp, case study §9). Run:
//   build/bin/r2r_identification --config configs/robustness-chain.yaml --devices 50 --operations 100
//   build/bin/r2r_identification --config FILE --points baseline,delay-1 --strategy nelder_mead --threads 2
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "r2r/adapt/plugin_loader.hpp"
#include "r2r/adapt/strategy_instance.hpp"
#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "r2r/experiment/montecarlo_settings.hpp"
#include "r2r/experiment/percentiles.hpp"
#include "r2r/experiment/robustness_plan.hpp"
#include "r2r/identify/sensor_lag.hpp"
#include "r2r/plant/plant_theta.hpp"

namespace r2r {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const char* const kUsage =
    "usage: r2r_identification --config FILE [--devices N] [--operations K] [--points A,B,...]\n"
    "                          [--strategy LABEL] [--threads T]\n"
    "Runs every device of each plant (point) of the robustness sweep in FILE under one of its strategies for K\n"
    "operations and prints, per plant, p10/p50/p90 across devices of each identified quantity against the\n"
    "plant's own at operation K (Markdown). Defaults: the sweep's N and K, every point, its first strategy,\n"
    "every core.\n";

// What one device showed at operation K; NaN where nothing was identified.
struct DeviceResult {
  double R_hat = kNaN;      // R̂ the next operation uses / R of operation K
  double R_capture = kNaN;  // what the capture's tail shows of R / R
  double offset = kNaN;     // identified − plant sensor offset, A
  double theta5 = kNaN, theta6 = kNaN, theta8 = kNaN;  // reading model / plant
  double theta10 = kNaN;    // reading model − plant θ10, S
  double theta10_ratio = kNaN;  // reading model / plant θ10 (NaN: the plant has no eddy loop)
  bool trusted = false;     // the reading model's last fit explained the held-open current
  double lag = kNaN;        // identified − plant total lag with θ10 = 0, s (NaN: not identifiable)
  double lag_true = 0.0;    // the plant's, as the coil's voltage and the read current show it, s
  bool lag_free = false;    // the lag was identifiable with θ10 free
  std::string error;
};

DeviceResult run_device(const RobustnessCell& cell, const StrategyPlugin& plugin, std::uint64_t seed,
                        std::uint64_t index, int operations) {
  DeviceResult r;
  Config config = cell.config;
  config.reading = ReadingSource::identified;  // r2rd's reading: the model identified from the held-open samples
  const Rho rho = montecarlo_device(config, seed, index);
  const StrategyProblem problem = strategy_problem(config, config.strategy, montecarlo_strategy_seed(seed, index));
  StrategyCreate made = StrategyInstance::create(plugin, problem);
  if (!made.ok()) {
    r.error = made.error.message;
    return r;
  }
  DeviceRun run(config, rho, seed, index, std::move(*made.instance));
  OperationRecord record;
  for (int k = 1; k <= operations; ++k) {
    const StrategyStatus s = run.step(&record);
    if (!s.ok()) {
      r.error = "operation " + std::to_string(k) + ": " + s.message;
      return r;
    }
  }
  const Rho truth = run.plant().rho_at(operations);
  const Theta theta = plant_theta(truth, config.plant.effects);
  const OperationPipeline& p = run.pipeline();
  r.R_hat = p.R_hat() / truth.R;
  r.R_capture = run.last_outcome().R_hat_capture / truth.R;
  if (p.sensor_offset().known()) r.offset = p.sensor_offset().offset() - config.plant.effects.current_sensor.offset;
  const ReadingModel& m = p.reading_model();
  if (m.known()) {
    r.theta5 = m.theta()(5) / theta(5);
    r.theta6 = m.theta()(6) / theta(6);
    r.theta8 = m.theta()(8) / theta(8);
    r.theta10 = m.theta10() - theta(Theta::kEddy);
    if (theta(Theta::kEddy) != 0.0) r.theta10_ratio = m.theta10() / theta(Theta::kEddy);
  }
  r.trusted = m.trusted();
  // The lag (identify/sensor_lag.hpp) on operation K's capture as the coil saw it: the voltage the coil was
  // given, the current less the sensor offset (the identified one, else the configured) over the configured gain.
  const Capture& c = run.last_capture();
  const ChainSensorOptions& chain = config.chain.current_sensor;
  const double offset = p.sensor_offset().known() ? p.sensor_offset().offset() : chain.offset;
  std::vector<double> i(c.i.begin(), c.i.end());
  for (double& x : i) x = (x - offset) / chain.gain;
  const std::span<const double> u = coil_voltage(run.last_planned(), c);
  const Theta nominal = strategy_problem(config, config.strategy, 0).theta_nominal;
  const CurrentSensorOptions& sensor = config.plant.effects.current_sensor;
  // The command pre-compensates a configured driver lag: the coil then lags it by the rest only.
  r.lag_true = sensor.delay / config.timeline.f_s + (sensor.cutoff > 0.0 ? 1.0 / (2.0 * M_PI * sensor.cutoff) : 0.0) +
               config.plant.effects.driver.lag - config.chain.driver.lag;
  if (m.known()) {
    const SensorLag fixed = identify_sensor_lag(u, i, p.R_hat(), config.timeline.f_s, nominal, m.theta(), false);
    if (fixed.identifiable) r.lag = fixed.lag - r.lag_true;
    r.lag_free = identify_sensor_lag(u, i, p.R_hat(), config.timeline.f_s, nominal, m.theta(), true).identifiable;
  }
  return r;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

// "p10 / p50 / p90" of `values` scaled by `scale`, with `digits` significant digits.
std::string bands(const std::vector<double>& values, double scale, int digits) {
  std::vector<double> scratch;
  const Percentiles q = percentiles(values, &scratch);
  char b[128];
  std::snprintf(b, sizeof b, "%.*g / %.*g / %.*g", digits, scale * q[0], digits, scale * q[2], digits, scale * q[4]);
  return b;
}

bool parse_int(const char* s, long long lo, long long* out) {
  char* end = nullptr;
  const long long v = std::strtoll(s, &end, 10);
  if (end == s || *end != '\0' || v < lo) return false;
  *out = v;
  return true;
}

int run(int argc, char** argv) {
  std::string config_path, points_arg, strategy_label;
  long long devices = -1, operations = -1, threads = 0;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    auto value = [&](const char* name) -> const char* {
      if (a + 1 >= argc) {
        std::fprintf(stderr, "r2r_identification: %s needs a value\n%s", name, kUsage);
        std::exit(2);
      }
      return argv[++a];
    };
    auto number = [&](const char* name, long long lo, long long* out) {
      const char* v = value(name);
      if (!parse_int(v, lo, out)) {
        std::fprintf(stderr, "r2r_identification: %s: expected an integer >= %lld, got '%s'\n", name, lo, v);
        std::exit(2);
      }
    };
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (arg == "--config") {
      config_path = value("--config");
    } else if (arg == "--devices") {
      number("--devices", 1, &devices);
    } else if (arg == "--operations") {
      number("--operations", 1, &operations);
    } else if (arg == "--threads") {
      number("--threads", 0, &threads);
    } else if (arg == "--points") {
      points_arg = value("--points");
    } else if (arg == "--strategy") {
      strategy_label = value("--strategy");
    } else {
      std::fprintf(stderr, "r2r_identification: unknown argument '%s'\n%s", arg.c_str(), kUsage);
      return 2;
    }
  }
  if (config_path.empty()) {
    std::fprintf(stderr, "r2r_identification: --config is required\n%s", kUsage);
    return 2;
  }
  std::ifstream file(config_path);
  if (!file) {
    std::fprintf(stderr, "r2r_identification: cannot read config '%s'\n", config_path.c_str());
    return 2;
  }
  std::stringstream text;
  text << file.rdbuf();
  ConfigLoad load = load_config_string(text.str(), config_path);
  if (!load.ok()) {
    std::fprintf(stderr, "r2r_identification: cannot use config '%s':\n%s", config_path.c_str(),
                 load.message().c_str());
    return 2;
  }
  RobustnessOverrides overrides;
  if (devices > 0) overrides.devices = static_cast<std::uint64_t>(devices);
  if (operations > 0) overrides.operations = static_cast<int>(operations);
  RobustnessPlan plan;
  const std::vector<ConfigError> errors = read_robustness_plan(load.config, text.str(), overrides, &plan);
  if (!errors.empty()) {
    std::fprintf(stderr, "r2r_identification: cannot use config '%s':\n", config_path.c_str());
    for (const ConfigError& e : errors) std::fprintf(stderr, "%s\n", e.str().c_str());
    return 2;
  }
  std::size_t variant = 0;
  if (!strategy_label.empty()) {
    variant = plan.variants.size();
    for (std::size_t v = 0; v < plan.variants.size(); ++v)
      if (plan.variants[v].label == strategy_label) variant = v;
    if (variant == plan.variants.size()) {
      std::fprintf(stderr, "r2r_identification: --strategy: no strategy labelled '%s' in %s; it has:",
                   strategy_label.c_str(), config_path.c_str());
      for (const RobustnessVariant& v : plan.variants) std::fprintf(stderr, " %s", v.label.c_str());
      std::fprintf(stderr, "\n");
      return 2;
    }
  }
  const std::vector<std::string> wanted = split(points_arg);
  for (const std::string& w : wanted) {
    const bool found =
        std::any_of(plan.points.begin(), plan.points.end(), [&](const RobustnessPoint& p) { return p.name == w; });
    if (!found) {
      std::fprintf(stderr, "r2r_identification: --points: no plant '%s' in %s; it has:", w.c_str(),
                   config_path.c_str());
      for (const RobustnessPoint& p : plan.points) std::fprintf(stderr, " %s", p.name.c_str());
      std::fprintf(stderr, "\n");
      return 2;
    }
  }
  std::vector<const RobustnessCell*> cells;
  for (const RobustnessCell& c : plan.cells) {
    if (c.variant != variant) continue;
    const std::string& name = plan.points[c.point].name;
    if (wanted.empty() || std::find(wanted.begin(), wanted.end(), name) != wanted.end()) cells.push_back(&c);
  }
  const PluginLoad plugin = find_strategy(plan.variants[variant].id);
  if (!plugin.ok()) {
    std::fprintf(stderr, "r2r_identification: %s\n", plugin.error.message.c_str());
    return 2;
  }

  // Every (cell, device) is one job; the threads take them in order.
  struct Job {
    const RobustnessCell* cell;
    std::uint64_t device;
  };
  std::vector<Job> jobs;
  for (const RobustnessCell* c : cells)
    for (std::uint64_t d = 0; d < c->settings.devices; ++d) jobs.push_back({c, d});
  std::vector<DeviceResult> results(jobs.size());
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t j; (j = next.fetch_add(1)) < jobs.size();)
      results[j] = run_device(*jobs[j].cell, *plugin.plugin, jobs[j].cell->settings.seed, jobs[j].device,
                              jobs[j].cell->settings.operations);
  };
  const unsigned n_threads =
      threads > 0 ? static_cast<unsigned>(threads) : std::max(1u, std::thread::hardware_concurrency());
  {
    std::vector<std::jthread> pool;
    for (unsigned t = 0; t < n_threads; ++t) pool.emplace_back(worker);
  }
  for (std::size_t j = 0; j < jobs.size(); ++j)
    if (!results[j].error.empty()) {
      std::fprintf(stderr, "r2r_identification: cell %s, device %llu: %s\n", jobs[j].cell->name.c_str(),
                   static_cast<unsigned long long>(jobs[j].device), results[j].error.c_str());
      return 1;
    }

  std::printf("Identified against the plant's own at operation K: p10 / p50 / p90 across devices\n\n");
  std::printf("| plant (N, K) | R̂/R | R_c/R over the known (count) | offset − plant, mA | θ̂5/θ5 | θ̂6/θ6 | θ̂8/θ8 | "
              "θ̂10 − θ10, mS | θ̂10/θ10 | trusted |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  struct LagRow {
    std::string name;
    std::size_t n = 0;
    double truth = 0.0;
    std::vector<double> error, ratio;
    int identified = 0, free = 0;
  };
  std::vector<LagRow> lag_rows;
  std::size_t at = 0;
  for (const RobustnessCell* c : cells) {
    const auto n = static_cast<std::size_t>(c->settings.devices);
    std::vector<double> R, Rc, off, t5, t6, t8, t10, t10r;
    int known_c = 0, trusted = 0;
    lag_rows.emplace_back();
    LagRow& lr = lag_rows.back();
    lr.name = plan.points[c->point].name;
    bool eddy = false;
    for (std::size_t d = 0; d < n; ++d) {
      const DeviceResult& r = results[at + d];
      R.push_back(r.R_hat);
      if (std::isfinite(r.R_capture)) Rc.push_back(r.R_capture);  // over the devices where the tail told
      known_c += std::isfinite(r.R_capture) ? 1 : 0;
      off.push_back(r.offset);
      t5.push_back(r.theta5);
      t6.push_back(r.theta6);
      t8.push_back(r.theta8);
      t10.push_back(r.theta10);
      t10r.push_back(r.theta10_ratio);
      eddy = eddy || std::isfinite(r.theta10_ratio);
      trusted += r.trusted ? 1 : 0;
      lr.error.push_back(r.lag);
      lr.ratio.push_back(r.lag_true > 0.0 ? (r.lag + r.lag_true) / r.lag_true : kNaN);
      lr.identified += std::isfinite(r.lag) ? 1 : 0;
      lr.free += r.lag_free ? 1 : 0;
      lr.truth = r.lag_true;
    }
    lr.n = n;
    at += n;
    std::printf("| %s (%zu, %d) | %s | %s (%d) | %s | %s | %s | %s | %s | %s | %d |\n",
                plan.points[c->point].name.c_str(), n, c->settings.operations, bands(R, 1.0, 5).c_str(),
                known_c > 0 ? bands(Rc, 1.0, 5).c_str() : "—", known_c, bands(off, 1e3, 3).c_str(),
                bands(t5, 1.0, 4).c_str(), bands(t6, 1.0, 4).c_str(), bands(t8, 1.0, 4).c_str(),
                bands(t10, 1e3, 3).c_str(), eddy ? bands(t10r, 1.0, 3).c_str() : "—", trusted);
  }
  std::printf("\nThe total lag δ = delay/f_s + 1/(2π f_c) + τ_u (identify/sensor_lag.hpp) on operation K's "
              "capture\n\n");
  std::printf("| plant (N) | δ of the plant, µs | θ10 = 0: identified | δ̂ − δ, µs (p10 / p50 / p90; inf: not "
              "identified) | δ̂/δ | θ10 free: identified |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (const LagRow& r : lag_rows)
    std::printf("| %s (%zu) | %.3g | %d | %s | %s | %d |\n", r.name.c_str(), r.n, r.truth * 1e6, r.identified,
                bands(r.error, 1e6, 3).c_str(), r.truth > 0.0 ? bands(r.ratio, 1.0, 4).c_str() : "—", r.free);
  return 0;
}

}  // namespace
}  // namespace r2r

int main(int argc, char** argv) { return r2r::run(argc, argv); }
