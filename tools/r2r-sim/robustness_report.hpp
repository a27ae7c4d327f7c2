// The numbers and words of a robustness sweep: each cell read at its operations (percentiles across devices at
// operation k), the comparison of R2R-IM with R2R-DM magnitude by magnitude, summary.json and report.md.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "robustness_output.hpp"

namespace r2r::sim {

// Index of the cell of point p and variant v (cells are point-major).
inline std::size_t cell_index(const RobustnessPlan& plan, std::size_t p, std::size_t v) {
  return p * plan.variants.size() + v;
}

// The percentiles of `quantity` across devices at operation k (1-based) of a cell; NaN when it has none.
const Percentiles& reading(const CellResult& r, int k, const std::string& quantity);
// The counts at operation k.
struct Counts {
  std::int64_t not_closed = 0, failures = 0, fallbacks = 0, clipped = 0;
  std::int64_t model_inadequate = 0;  // devices whose model-adequacy alarm is raised after operation k
  std::int64_t false_closed = 0, missed_closed = 0, closed_unread = 0;  // the closed detector against the truth
};
Counts counts_at(const CellResult& r, int k);

// The θ̂_j whose median θ̂_j/θ_j,true at operation k moved most from the baseline's at the same k: j and the
// change of the median (0 and NaN when there is no baseline or no θ column).
struct ThetaShift {
  int j = 0;
  double change = 0.0;
};
ThetaShift largest_theta_shift(const SweepJob& job, const std::vector<CellResult>& results, std::size_t cell, int k);

// R2R-IM against R2R-DM on one plant, each at its own K (§10's claims): IM tracks better (median NRMSE_z below
// DM's), lands as narrowly in time (p10–p90 width of t_c − t_ref at most DM's), and lands softly (median
// v_c / v_c,30V at most robustness.soft_landing). IM keeps its advantage where it tracks better and lands softly.
struct Verdict {
  std::size_t point = 0;
  double im_nrmse = 0, dm_nrmse = 0, im_v_c = 0, dm_v_c = 0, im_t_c_width = 0, dm_t_c_width = 0;
  bool tracking = false, timing = false, soft = false;
  bool held() const { return tracking && soft; }
};
Verdict compare(const SweepJob& job, const std::vector<CellResult>& results, const RobustnessComparison& c,
                std::size_t point);

// The points of an effect in the order of their distance from the baseline's magnitude (then as written),
// the baseline first when the plan has it.
std::vector<std::size_t> effect_points_by_severity(const RobustnessPlan& plan, const RobustnessEffect& effect);

std::string sweep_report_markdown(const SweepJob& job, const std::vector<CellResult>& results, bool figures);
nlohmann::json sweep_summary_json(const SweepJob& job, const std::vector<CellResult>& results);

}  // namespace r2r::sim
