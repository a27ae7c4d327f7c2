// From the per-device records of one strategy to what the case study reports (§9): per operation the
// percentiles across devices of every recorded quantity and the counts of the outcomes, the worst devices at the
// last operation, the mean uncontrolled v_c, and which θ̂_j converge.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "r2r/experiment/device_record.hpp"
#include "r2r/experiment/montecarlo_runner.hpp"
#include "r2r/experiment/percentiles.hpp"
#include "r2r/experiment/record_source.hpp"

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
  // Per operation: the closed detector (read_closed) against the simulator's gap (record_flag::kFalseClosed,
  // kMissedClosed, kClosedUnread). In the summary and the sweep, not in the percentile CSV.
  std::vector<std::int64_t> false_closed, missed_closed, closed_unread;

  const Percentiles& at(int k, std::size_t q) const { return bands[static_cast<std::size_t>(k) * quantities.size() + q]; }
  // Index of the quantity `name`; quantities.size() when absent.
  std::size_t index(const std::string& name) const;
};

// The device with the largest value at the last operation (NaN ranks as +∞; ties: the lowest index).
struct WorstDevice {
  std::uint64_t device = 0;
  double value = 0.0;  // NaN when the worst has no value (e.g. not closed)
};

// Everything §9 reports of one strategy's records: the percentile table, the worst devices at the last
// operation with their z(t), and the mean uncontrolled v_c.
struct RecordSummary {
  PercentileTable table;
  WorstDevice worst_nrmse;                // by NRMSE_z at operation K
  WorstDevice worst_t_c;                  // by |t_c − t_ref| at operation K
  std::vector<float> worst_nrmse_z_last;  // z(t_k) at operation K of those two devices, m
  std::vector<float> worst_t_c_z_last;
  double mean_uncontrolled_v_c = 0.0;     // over devices with a finite value, summed in device order, m/s
  int passes = 0;                         // how often the source was read
};

// What the summary may hold of the records at once: the values and flags of a block of operations for every
// device. At N = 10 000 and 14 fields, 128 MiB are 236 operations: three passes over the records of K = 600.
inline constexpr std::size_t kSummaryMemoryBudget = std::size_t{128} << 20;

// Summarises `source`, which must hold exactly the devices listed in `devices` (ascending), once each, each
// fitting `layout`. The table is computed in blocks of operations, one pass over the source per block, each
// block as large as `memory_budget` bytes allow (at least one operation); within a block the operations are
// spread over `threads` threads. The result is the same bits for any budget, thread count and visiting order.
// "" or what went wrong (the source's error, a device missing, twice or not expected, a record of another layout).
std::string summarise_records(const RecordLayout& layout, std::span<const std::uint64_t> devices,
                              const RecordSource& source, int threads, std::size_t memory_budget, RecordSummary* out);

// The same over the records of a run (in memory, or streamed from their files): every device 0..N−1 when
// streamed, else the devices of records.devices (ascending; all must be present).
std::string summarise_records(const RecordLayout& layout, const StrategyRecords& records, int threads,
                              std::size_t memory_budget, RecordSummary* out);

// The percentile table alone of records in memory (all present); throws std::invalid_argument when they do not
// fit the layout.
PercentileTable percentile_table(const RecordLayout& layout, const StrategyRecords& records, int threads);

// §9: a parameter converges when at K its θ̂_j/θ_j,true has median within 1 % of 1 and p10–p90 width under 2 %.
inline constexpr double kConvergedMedianTolerance = 0.01;
inline constexpr double kConvergedBandWidth = 0.02;
bool converged(const Percentiles& ratio_at_K);

}  // namespace r2r
