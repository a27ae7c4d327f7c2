// The per-device, per-operation records of one Monte Carlo run read back from its result directories, without
// any plugin: DIR/manifest.json and DIR/records/<label>/. What `r2r-sim export` writes out.
//
// A run is one directory (shard 0/1), the directories of all its shards (--shard k/n), or one directory of a
// `montecarlo --device-index` run (records/<label>/selection.rec holding just those devices).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "montecarlo_job.hpp"
#include "r2r/experiment/montecarlo_runner.hpp"
#include "status.hpp"

namespace r2r::sim {

inline constexpr const char* kSelectionFileName = "selection.rec";

struct RunRecords {
  MonteCarloJob job;                     // rebuilt from the manifest (config text, settings, fingerprints)
  std::vector<std::uint64_t> devices;    // the devices recorded, ascending: 0..N-1, or the --device-index ones
  bool selection = false;                // a --device-index run
  std::vector<StrategyRecords> records;  // per strategy, compact: records[s].devices[k] is device devices[k]
};

// Reads and checks everything (manifests of one run, every record file's fingerprint, label, layout, checksum;
// every device exactly once). Exit 2 naming the directory or file on any problem, and when devices are missing
// (an interrupted run: --resume it; a shard directory not given).
Status load_run_records(const std::vector<std::string>& dirs, RunRecords* out);

// The device indices of a --device-index run's manifest; empty for an ordinary run.
std::vector<std::uint64_t> manifest_device_index(const nlohmann::json& manifest);

}  // namespace r2r::sim
