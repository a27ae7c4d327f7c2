// The robustness sweep of case study §11: a plan of cells, each an ordinary Monte Carlo (§9) of one strategy
// variant on one plant: the plant of §2 (the baseline), one effect of §11 at one magnitude, or a bundle of
// effects. The plan is the `robustness` section of a config whose other sections are the base of every cell:
//
//   robustness:
//     devices: 200            # N per cell (devices 0..N-1 of seed S, §8: the same devices in every cell)
//     operations: 600         # K of a variant that gives none
//     seed: 1                 # S
//     chunk_devices: 20       # devices per checkpoint file
//     threads: 0              # 0: every core
//     baseline: true          # the cell of the plant of §2 for every variant
//     effects:                # one at a time, each at every magnitude
//       - name: eddy
//         key: plant.effects.eddy.epsilon     # the config key each value sets ...
//         values: [0.01, 0.02, 0.05, 0.1]
//       - name: filter                        # ... or points, each with its own overlay
//         points: [{value: 20, label: 50kHz, set: {plant: {effects: {current_sensor: {cutoff: 50000}}}}}]
//     bundles:
//       - {name: realistic, set: {plant: {effects: {preset: realistic}}}}
//     strategies:             # the variants: a strategy, optionally with a config overlay of its own
//       - {label: nelder_mead, strategy: {id: nelder_mead}}
//       - {label: ceres, strategy: {id: ceres}, devices: 20, operations: 30}   # the first 20 devices only
//       - {label: r2r_dm_sensor, strategy: {id: r2r_dm}, set: {plant: {effects: {impact_sensor: {sigma_r: 0.1}}}}}
//     comparisons:            # what the report answers: where does R2R-IM lose its advantage over R2R-DM?
//       - {im: nelder_mead, dm: r2r_dm_sensor}
//
// A cell's config is the base (the file without its robustness, montecarlo and strategies sections) with the
// point's overlay and then the variant's merged in (mappings key by key, anything else replaced), its strategy
// the base `strategy` with the variant's merged in, and a montecarlo section of N, K, S and the chunk size. Every
// cell is loaded and validated by the config loader like any config, and a problem is reported at the line of
// the sweep file that caused it ("sweep.yaml:14:31: robustness.effects[0].values[2]: plant.effects.eddy.epsilon:
// must be in [0, 1], got 1.5 (cell eddy-1.5/nelder_mead)"). docs/robustness.md describes the design.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "r2r/config/config.hpp"
#include "r2r/experiment/montecarlo_settings.hpp"

namespace r2r {

namespace robustness_defaults {
inline constexpr std::uint64_t kDevices = 200;      // N per cell
inline constexpr int kOperations = 600;             // K (§9)
inline constexpr std::uint64_t kSeed = 1;           // S (§8)
inline constexpr std::uint64_t kChunkDevices = 20;  // devices per checkpoint file
inline constexpr int kThreads = 0;                  // 0: every core
// v_c / v_c,30V at or below which a landing counts as soft, 1 (the reach criterion of docs/strategies.md).
inline constexpr double kSoftLanding = 0.05;
}  // namespace robustness_defaults

struct RobustnessSettings {
  std::uint64_t devices = robustness_defaults::kDevices;
  int operations = robustness_defaults::kOperations;
  std::uint64_t seed = robustness_defaults::kSeed;
  std::uint64_t chunk_devices = robustness_defaults::kChunkDevices;
  int threads = robustness_defaults::kThreads;
  bool baseline = true;
  double soft_landing = robustness_defaults::kSoftLanding;
};

// One plant of the plan.
struct RobustnessPoint {
  enum class Kind { baseline, effect, bundle };
  Kind kind = Kind::baseline;
  std::string name;         // its directory: "baseline", "<effect>-<label>", "<bundle>"
  std::string group;        // the effect's or bundle's name ("" for the baseline)
  std::string label;        // the magnitude as written in names and tables ("0.02", "50kHz")
  double magnitude = 0.0;   // an effect's magnitude (the x of its figure); 0 otherwise
  std::vector<int> reads;   // operations its effect asks to read besides the variants' own
  std::string overlay_yaml; // what the point merges into the base, as YAML ("{}" for the baseline)
};

// An effect of §11 swept over magnitudes, one at a time.
struct RobustnessEffect {
  std::string name;
  std::string title;          // for figures and tables, e.g. "eddy currents"
  std::string axis;           // the magnitude's axis label, e.g. "epsilon = R/R_e [1]"
  double baseline_magnitude;  // where the baseline sits on that axis
  std::vector<std::size_t> points;  // indices into RobustnessPlan::points, in the order written
};

struct RobustnessBundle {
  std::string name, title;
  std::size_t point = 0;
};

// A strategy as the sweep runs it: a strategy spec, its own config overlay (e.g. an impact sensor that only
// R2R-DM reads, a model switch), its K and the operations at which it is read.
struct RobustnessVariant {
  std::string label;         // directory and legend (a-z, 0-9, '_', '-')
  std::string id;            // the strategy plugin
  std::uint64_t devices = 0; // its N: devices 0..N-1 of the sweep's (a costly strategy may run fewer)
  int operations = 0;        // K
  std::vector<int> reads;    // ascending, each in 1..K, the last K
  std::string overlay_yaml;  // its `set`, as YAML ("{}" when none)
};

// Two variants the report compares magnitude by magnitude: R2R-IM against R2R-DM (§10's claims).
struct RobustnessComparison {
  std::size_t im = 0, dm = 0;  // indices into RobustnessPlan::variants
};

struct RobustnessCell {
  std::size_t point = 0, variant = 0;
  std::string name;            // "<point>/<variant>": its directory under the sweep's cells/
  std::string config_text;     // the composed config, YAML (what the cell's Monte Carlo manifest keeps)
  Config config;               // loaded from config_text (its strategies: the variant's one)
  MonteCarloSettings settings; // N, K, S, chunk size, labels {variant label}
  std::vector<int> reads;      // the variant's reads and the point's (those ≤ K), ascending
};

struct RobustnessPlan {
  RobustnessSettings settings;
  std::vector<RobustnessPoint> points;     // the baseline first, then each effect's points, then the bundles
  std::vector<RobustnessEffect> effects;
  std::vector<RobustnessBundle> bundles;
  std::vector<RobustnessVariant> variants;
  std::vector<RobustnessComparison> comparisons;
  std::vector<RobustnessCell> cells;       // point-major: every variant of points[0], then of points[1], ...
  std::size_t baseline_point() const;      // index of the baseline, points.size() when it is not in the plan
};

// Command-line overrides of the section (absent: the section's value).
struct RobustnessOverrides {
  std::optional<std::uint64_t> devices;  // N; a variant's own N is capped by it
  std::optional<int> operations;  // every variant's K; reads beyond it are dropped, K is read
  std::optional<std::uint64_t> seed;
  std::optional<int> threads;
};

// The keys of the section, and of its entries, in documentation order (docs/config.md is tested against them).
const std::vector<std::string>& robustness_keys();
const std::vector<std::string>& robustness_effect_keys();
const std::vector<std::string>& robustness_point_keys();
const std::vector<std::string>& robustness_bundle_keys();
const std::vector<std::string>& robustness_strategy_keys();
const std::vector<std::string>& robustness_comparison_keys();

// Reads config.sections["robustness"] of the config loaded from `config_text` and composes, loads and validates
// every cell. Every problem is returned, positioned in config.source (empty on success). A config without the
// section, with a top-level `strategies` list (the variants are the section's), or a plan without cells is an
// error.
std::vector<ConfigError> read_robustness_plan(const Config& config, const std::string& config_text,
                                              const RobustnessOverrides& overrides, RobustnessPlan* out);

// The noise floor of J (§11 "Model adequacy") on the plant of `config`: J_noise = N_s (σ² + Δ²/12) / f_s with σ
// the white current noise, Δ = 2·adc_range / 2^adc_bits the ADC's step when the current is quantised (else no
// Δ term) and N_s the window's samples. A²·s; 0 for a noise-free, unquantised sensor.
double noise_floor_J(const Config& config);

}  // namespace r2r
