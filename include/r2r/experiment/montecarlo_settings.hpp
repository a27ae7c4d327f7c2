// The `montecarlo` section of a config (case study §9) and the strategies the experiment runs side by side.
//
//   montecarlo:
//     devices: 10000        # N, devices 0..N−1 of seed S (§8)
//     operations: 600       # K per device
//     seed: 1               # S: devices and noise streams
//     chunk_devices: 100    # devices per checkpoint file
//     threads: 0            # 0: every core
//     labels: [r2r_im, r2r_dm]   # optional, one per strategy: the output directory names
//
// The strategies are Config::strategies, or R2R-IM (nelder_mead) and R2R-DM (r2r_dm) when that list is empty.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "r2r/config/config.hpp"

namespace r2r {

namespace montecarlo_defaults {
inline constexpr std::uint64_t kDevices = 10000;     // N (§9)
inline constexpr int kOperations = 600;              // K (§9)
inline constexpr std::uint64_t kSeed = 1;            // S (§8)
inline constexpr std::uint64_t kChunkDevices = 100;  // devices per checkpoint record file
inline constexpr int kThreads = 0;                   // 0: std::thread::hardware_concurrency()
}  // namespace montecarlo_defaults

struct MonteCarloSettings {
  std::uint64_t devices = montecarlo_defaults::kDevices;
  int operations = montecarlo_defaults::kOperations;
  std::uint64_t seed = montecarlo_defaults::kSeed;
  std::uint64_t chunk_devices = montecarlo_defaults::kChunkDevices;
  int threads = montecarlo_defaults::kThreads;
  std::vector<std::string> labels;  // empty: derived from the strategies (experiment_strategies)
  // "" when usable; else one "key: message" per line (keys "devices", "operations", ...).
  std::string validate() const;
};

// The keys of the section, in documentation order (docs/config.md's montecarlo table is tested against it).
const std::vector<std::string>& montecarlo_keys();

// Reads config.sections["montecarlo"] (absent: the defaults) with the config reader, so that errors carry the
// config file's own lines ("paper.yaml:61:3: montecarlo.devics: unknown key; did you mean 'devices'?").
// Range problems are reported at their key. Empty on success.
std::vector<ConfigError> read_montecarlo_settings(const Config& config, MonteCarloSettings* out);

// One strategy of the experiment: its label (output directory, figure legend) and what to create.
struct ExperimentStrategy {
  std::string label;
  StrategySpec spec;
};

// config.strategies (or nelder_mead + r2r_dm) with labels: settings.labels when given (one per strategy), else
// nelder_mead → r2r_im, r2r_dm → r2r_dm, r2r_dm with option impact: first → r2r_dm_first, any other → its id;
// a label used twice gets _2, _3, ... On a problem returns {} and sets *error.
std::vector<ExperimentStrategy> experiment_strategies(const Config& config, const MonteCarloSettings& settings,
                                                      std::string* error);

// The label rule above for one spec (without the de-duplication).
std::string default_strategy_label(const StrategySpec& spec);

}  // namespace r2r
