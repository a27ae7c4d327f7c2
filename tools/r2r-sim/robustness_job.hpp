// What `robustness` and `merge` of its shards share: the sweep a directory belongs to (the plan of cells, each
// an ordinary Monte Carlo job of one strategy) and the sweep's manifest, DIR/manifest.json.
//
// A sweep directory:
//   DIR/manifest.json                    the sweep: config text, overrides, shard, cells, complete
//   DIR/cells/<point>/<variant>/         one Monte Carlo directory per cell (its manifest.json and records/,
//                                        exactly what `r2r-sim montecarlo` writes for that cell's config)
// and, once complete and not sharded, the results (robustness_output.hpp).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "montecarlo_job.hpp"
#include "r2r/experiment/robustness_plan.hpp"
#include "status.hpp"

namespace r2r::sim {

inline constexpr const char* kSweepManifestFormat = "r2r-robustness-manifest/1";
inline constexpr const char* kCellsDir = "cells";

struct SweepJob {
  std::string config_source;        // the --config path as given
  std::string config_text;          // its bytes (the manifest keeps them for merge)
  Config config;                    // the sweep file as loaded
  RobustnessOverrides overrides;    // from the command line (kept in the manifest)
  RobustnessPlan plan;
  std::vector<MonteCarloJob> cells;  // parallel to plan.cells: each cell's Monte Carlo (one strategy)
};

// Loads FILE and its plan, composing and validating every cell; exit 2 with every problem (file:line, key).
Status load_sweep(const std::string& path, const RobustnessOverrides& overrides, SweepJob* job);
// The same from a manifest's stored config text (merge: no plugins are loaded; cell jobs get layouts only).
Status load_sweep_text(const std::string& text, const std::string& source, const RobustnessOverrides& overrides,
                       SweepJob* job);

// Finds every cell's plugin and creates it once for device 0, so that a strategy that cannot be found or refuses
// its options (or the cell's plant) is reported before any work; fills the cells' fingerprints.
Status prepare_sweep(SweepJob* job);

// FNV-1a 64 over every cell's name and run fingerprint: what --resume and merge compare.
std::uint64_t plan_fingerprint(const SweepJob& job);

// DIR/cells/<cell name>.
std::filesystem::path cell_dir(const std::filesystem::path& dir, const RobustnessCell& cell);

// What one invocation did in a cell (the manifest's timing, never a result).
struct CellTiming {
  std::uint64_t units_run = 0, units_resumed = 0;
  std::int64_t operations = 0;
  double seconds = 0.0;
};

nlohmann::json sweep_manifest_json(const SweepJob& job, const Shard& shard, bool complete,
                                   const std::vector<CellTiming>& timings, int threads);
// Reads DIR/manifest.json of a sweep: the job rebuilt from its config text and overrides (the plan's fingerprint
// is checked against the stored one only by the caller, which has the cells' fingerprints), shard, complete.
Status read_sweep_manifest(const std::filesystem::path& dir, SweepJob* job, Shard* shard, bool* complete,
                           std::string* fingerprint);
// Whether DIR/manifest.json is a sweep's (not a Monte Carlo's).
bool is_sweep_dir(const std::filesystem::path& dir);

}  // namespace r2r::sim
