// From the per-device records of one strategy to what the case study reports (§9): per operation the
// percentiles across devices of every recorded quantity and the counts of the outcomes, the worst devices at the
// last operation, the mean uncontrolled v_c, and which θ̂_j converge.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "r2r/experiment/device_record.hpp"
#include "r2r/experiment/montecarlo_runner.hpp"
#include "r2r/experiment/percentiles.hpp"

namespace r2r {

// One column group of percentiles.csv.
struct Quantity {
  std::string name;   // v_c, v_c_rel, t_c_error, t_near_error, nrmse_z, J, theta<j>_ratio
  int field = 0;      // RecordField or theta_field()
  bool relative = false;  // divided by the device's uncontrolled v_c (v_c_rel)
  int theta = 0;      // j for theta<j>_ratio, else 0
};
std::vector<Quantity> percentile_quantities(const RecordLayout& layout);

struct PercentileTable {
  std::vector<Quantity> quantities;
  int operations = 0;
  std::uint64_t devices = 0;
  std::vector<Percentiles> bands;  // [k · quantities + q], k 0-based
  // Per operation: not held closed at t_f, failures (not closed after the pull-in), fallbacks, clipped profiles.
  std::vector<std::int64_t> not_closed, failures, fallbacks, clipped;
  // Per operation: devices whose model-adequacy alarm (§11) is raised (record_flag::kModelInadequate). Not in
  // the percentile CSV of a plain run (whose bytes stay those of the runs in docs/results); the robustness
  // sweep reports it as the alarm rate of a cell.
  std::vector<std::int64_t> model_inadequate;

  const Percentiles& at(int k, std::size_t q) const { return bands[static_cast<std::size_t>(k) * quantities.size() + q]; }
  // Index of the quantity `name`; quantities.size() when absent.
  std::size_t index(const std::string& name) const;
};

// Percentiles over every device of `records` (all must be present), operation by operation, computed on
// `threads` threads (each operation independently: the table is the same for any thread count).
PercentileTable percentile_table(const RecordLayout& layout, const StrategyRecords& records, int threads);

// The device with the largest value at the last operation (NaN ranks as +∞; ties: the lowest index).
struct WorstDevice {
  std::uint64_t device = 0;
  double value = 0.0;  // NaN when the worst has no value (e.g. not closed)
};
WorstDevice worst_by_nrmse_z(const RecordLayout& layout, const StrategyRecords& records);
WorstDevice worst_by_t_c_error(const RecordLayout& layout, const StrategyRecords& records);  // by |t_c − t_ref|

// Mean over devices of the uncontrolled v_c (finite values only), m/s.
double mean_uncontrolled_v_c(const StrategyRecords& records);

// §9: a parameter converges when at K its θ̂_j/θ_j,true has median within 1 % of 1 and p10–p90 width under 2 %.
inline constexpr double kConvergedMedianTolerance = 0.01;
inline constexpr double kConvergedBandWidth = 0.02;
bool converged(const Percentiles& ratio_at_K);

}  // namespace r2r
