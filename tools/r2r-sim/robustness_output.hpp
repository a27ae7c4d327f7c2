// The result directory of a robustness sweep, written from the cells' records only, so that `robustness` and
// `merge` of its shards produce the same bytes:
//   DIR/cells/<point>/<variant>/percentiles.csv   every operation of every cell (the Monte Carlo's columns)
//   DIR/cells.csv                                 one row per cell and operation read (the numbers of the report)
//   DIR/effects/<effect>/<variant>-k<k>.csv       the figures' data: one row per magnitude
//   DIR/bundles/<bundle>.csv                      the bundle figure's data: one row per variant and read
//   DIR/figures/effect_<effect>.{png,svg}, bundle_<bundle>.{png,svg}   (gnuplot, tools/plot/robustness_*.gp)
//   DIR/summary.json, DIR/report.md               (report.md last)
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "montecarlo_output.hpp"
#include "r2r/experiment/montecarlo_summary.hpp"
#include "robustness_job.hpp"
#include "status.hpp"

namespace r2r::sim {

// What one cell's records reduce to.
struct CellResult {
  PercentileTable table;    // every operation
  double J_noise = 0.0;     // the noise floor of J on the cell's plant (§11), A²·s
  std::string effects_text;  // the cell's plant beyond §2 (effects_text), "none" for the baseline
  std::string effects_json;  // the same as JSON
};
CellResult summarise_cell(const SweepJob& job, std::size_t cell, const StrategyRecords& records, int threads);

// Writes everything listed above. *headline (if given) gets a one-line summary for stdout.
Status write_sweep_outputs(const SweepJob& job, const std::vector<CellResult>& results, const std::filesystem::path& dir,
                           const OutputOptions& options, std::string* headline);

}  // namespace r2r::sim
