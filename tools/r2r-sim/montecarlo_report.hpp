// The words and numbers of a Monte Carlo result directory: report.md (figures and the key numbers of each
// strategy side by side, against case study §9–§10), summary.json (the same numbers for scripts) and the
// sensitivity table as CSV and Markdown.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "montecarlo_job.hpp"
#include "r2r/experiment/montecarlo_summary.hpp"
#include "r2r/experiment/sensitivity.hpp"

namespace r2r::sim {

// What one strategy's records reduce to.
struct StrategySummary {
  const RunnerStrategy* strategy = nullptr;
  PercentileTable table;
  WorstDevice worst_nrmse;  // at operation K
  WorstDevice worst_t_c;    // by |t_c − t_ref| at operation K
  std::vector<float> worst_nrmse_z_last, worst_t_c_z_last;  // their z(t_k) at operation K, m
  double mean_uncontrolled_v_c = 0.0;  // m/s
  std::int64_t total_failures = 0, total_fallbacks = 0, total_not_closed = 0, total_clipped = 0;  // over all ops
  // The closed detector against the truth, over all operations (PercentileTable::false_closed, …).
  std::int64_t total_false_closed = 0, total_missed_closed = 0, total_closed_unread = 0;
};
// "" or what went wrong reading the records (a streamed run reads its record files back, in passes of at most
// `memory_budget` bytes).
std::string summarise(const RunnerStrategy& strategy, const StrategyRecords& records, int threads,
                      std::size_t memory_budget, StrategySummary* out);

struct ReportInput {
  const MonteCarloJob* job = nullptr;
  std::vector<StrategySummary> strategies;
  SensitivityTable sensitivity;
  bool figures = false;  // the figures were produced (gnuplot found)
};

std::string report_markdown(const ReportInput& in);
nlohmann::json summary_json(const ReportInput& in);

std::string sensitivity_csv(const SensitivityTable& t);
// The Markdown table with a line on how it was computed (what `r2r-sim sensitivity` prints).
std::string sensitivity_markdown(const SensitivityTable& t, const Config& config);

}  // namespace r2r::sim
