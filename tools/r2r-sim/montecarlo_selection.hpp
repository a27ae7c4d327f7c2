// `r2r-sim montecarlo --device-index i[,j...]`: the Monte Carlo of a few chosen devices of seed S, e.g. the worst
// ones of a large run looked at again. Device i is a function of (config, strategy, S, i) alone, so its records
// are bit for bit those of the full run's device i. The result directory is a montecarlo one over the chosen
// devices (percentiles, worst, figures, report, summary.json with device_index), with their records in
// records/<label>/selection.rec (for `export`) and the selection in manifest.json. No chunks, no --resume, no
// --shard: a few devices take seconds.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "montecarlo_job.hpp"
#include "status.hpp"

namespace r2r::sim {

// "3,17,4" into ascending distinct indices, each < `devices` (N of the run). Exit 2 naming the bad element.
Status parse_device_index(const std::string& text, std::uint64_t devices, std::vector<std::uint64_t>* out);

struct SelectionOptions {
  int threads = 1;
  bool progress_bar = false;
  bool plot = true;
};

// Runs job.device_index (set) for every strategy on `threads` threads and writes DIR.
Status run_device_selection(const MonteCarloJob& job, const std::filesystem::path& dir, const SelectionOptions& options);

}  // namespace r2r::sim
