// The result directory of a Monte Carlo, written from the per-device records only, so that `montecarlo` and
// `merge` of its shards produce the same bytes:
//   DIR/<label>/percentiles.csv, DIR/<label>/worst.csv           (committed first: the figures read them)
//   DIR/figures/fig_{a_v_c,b_nrmse_z,c_t_c_error,d_worst_z}.{png,svg}, and fig_e_theta_<label>.{png,svg} for
//   every strategy (gnuplot, tools/plot/mc_*.gp)
//   DIR/sensitivity.csv, DIR/sensitivity.md, DIR/summary.json, DIR/report.md  (report.md last)
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "montecarlo_job.hpp"
#include "r2r/experiment/montecarlo_summary.hpp"
#include "status.hpp"

namespace r2r::sim {

struct OutputOptions {
  int threads = 1;    // for the percentile tables
  bool plot = true;   // false: no figures (--no-plot)
  std::size_t memory_budget = kSummaryMemoryBudget;  // bytes of streamed records the summary holds at once
};

// Writes everything listed above; every strategy's records must be complete. *headline (if given) gets a
// one-line summary for stdout.
Status write_montecarlo_outputs(const MonteCarloJob& job, const std::vector<StrategyRecords>& records,
                                const std::filesystem::path& dir, const OutputOptions& options, std::string* headline);

// "fig_e_theta_<label>": figure (e) of one strategy.
inline std::string theta_figure_stem(const std::string& label) { return "fig_e_theta_" + label; }

// percentiles.csv of one table: k, <quantity>_p10..p90 for every quantity, not_closed, failures, fallbacks,
// clipped. Shortest round-trip numbers; +inf as "inf".
std::string percentiles_csv(const PercentileTable& table);

}  // namespace r2r::sim
