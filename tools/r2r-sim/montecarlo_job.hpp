// What `montecarlo` and `merge` share: the experiment a directory belongs to (config, settings, strategies with
// their record layouts and fingerprints) and its manifest, DIR/manifest.json, which lets `merge` rebuild the
// experiment from the shard directories alone (no plugins needed) and `--resume` refuse a different run.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "r2r/config/config.hpp"
#include "r2r/experiment/montecarlo_plan.hpp"
#include "r2r/experiment/montecarlo_runner.hpp"
#include "r2r/experiment/montecarlo_settings.hpp"
#include "status.hpp"

namespace r2r::sim {

inline constexpr const char* kManifestFormat = "r2r-montecarlo-manifest/1";
inline constexpr const char* kManifestName = "manifest.json";
inline constexpr const char* kRecordsDir = "records";

struct MonteCarloJob {
  Config config;
  std::string config_source;  // the --config path as given (reports name it)
  std::string config_text;    // the file's bytes (the manifest keeps them for merge)
  MonteCarloSettings settings;
  std::vector<RunnerStrategy> strategies;
  std::vector<std::uint64_t> device_index;  // montecarlo --device-index: only these devices (empty: 0..N-1)
};

// How many devices the results describe: the --device-index selection, else N.
inline std::uint64_t devices_in_results(const MonteCarloJob& job) {
  return job.device_index.empty() ? job.settings.devices : job.device_index.size();
}
// "N = 200", or "devices 3, 17 of N = 200" for a --device-index run (figure titles, the report).
inline std::string devices_text(const MonteCarloJob& job) {
  std::string list;
  for (std::uint64_t i : job.device_index) list += (list.empty() ? "" : ", ") + std::to_string(i);
  const std::string n = "N = " + std::to_string(job.settings.devices);
  return list.empty() ? n : (job.device_index.size() == 1 ? "device " : "devices ") + list + " of " + n;
}

// Loads FILE (validated), its montecarlo section and the strategies; exit 2 on any problem.
Status load_job_config(const std::string& path, MonteCarloJob* job);
// Settings errors of the montecarlo section (or of command-line overrides), one per line.
Status check_settings(const MonteCarloSettings& settings, const std::string& origin);

// Finds every strategy's plugin (exit 2 naming the id and what was found), creates it once for device 0 so that
// bad options are reported before any work, and fills layouts and fingerprints.
Status prepare_strategies(MonteCarloJob* job);

// The manifest of a run directory: config (text and source), settings, shard, strategies (label, id, options,
// plugin version, fingerprint), whether the shard is complete, and the timing of the last invocation.
nlohmann::json manifest_json(const MonteCarloJob& job, const Shard& shard, bool complete, double seconds,
                             std::int64_t operations, int threads);
Status write_manifest(const std::filesystem::path& dir, const nlohmann::json& manifest);

// Rebuilds the job of a run directory from its manifest (for merge): config from the stored text, settings,
// strategies with layouts and the stored fingerprints, which are checked against the recomputed ones.
Status read_manifest(const std::filesystem::path& dir, MonteCarloJob* job, Shard* shard, bool* complete);

// "0123456789abcdef".
std::string hex64(std::uint64_t x);

}  // namespace r2r::sim
