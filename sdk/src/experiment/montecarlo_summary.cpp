#include "r2r/experiment/montecarlo_summary.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <thread>

namespace r2r {

std::vector<Quantity> percentile_quantities(const RecordLayout& layout) {
  std::vector<Quantity> q{{"v_c", kFieldVc, false, 0},
                          {"v_c_rel", kFieldVc, true, 0},
                          {"t_c_error", kFieldTcError, false, 0},
                          {"t_near_error", kFieldTnearError, false, 0},
                          {"nrmse_z", kFieldNrmseZ, false, 0},
                          {"J", kFieldJ, false, 0}};
  for (std::size_t a = 0; a < layout.adapted.size(); ++a)
    q.push_back({"theta" + std::to_string(layout.adapted[a]) + "_ratio", layout.theta_field(a), false,
                 layout.adapted[a]});
  return q;
}

std::size_t PercentileTable::index(const std::string& name) const {
  for (std::size_t q = 0; q < quantities.size(); ++q)
    if (quantities[q].name == name) return q;
  return quantities.size();
}

namespace {

// The largest value so far, NaN ranked +∞, ties to the lowest device index whatever the visiting order.
struct WorstTracker {
  bool have = false;
  double rank = 0.0;
  WorstDevice worst;
  std::vector<float> z_last;
  void offer(std::uint64_t device, double value, const std::vector<float>& z) {
    const double r = std::isnan(value) ? INFINITY : value;
    if (have && !(r > rank) && !(r == rank && device < worst.device)) return;
    have = true;
    rank = r;
    worst = {device, value};
    z_last = z;
  }
};

// The records of operations [k0, k0 + width) of every device, by slot (the device's place in the list):
// values[(i · width + k − k0) · fields + f], flags[i · width + k − k0].
struct Block {
  int k0 = 0, width = 0, fields = 0;
  std::vector<float> values;
  std::vector<std::uint8_t> flags;
  float value(std::size_t i, int k, int field) const {
    return values[(i * static_cast<std::size_t>(width) + static_cast<std::size_t>(k - k0)) *
                      static_cast<std::size_t>(fields) +
                  static_cast<std::size_t>(field)];
  }
  std::uint8_t flag(std::size_t i, int k) const {
    return flags[i * static_cast<std::size_t>(width) + static_cast<std::size_t>(k - k0)];
  }
};

// The rows of operations [block.k0, block.k0 + block.width) of the table, each operation on one of `threads`
// threads.
void tabulate(const Block& block, const std::vector<double>& v_c_unc, int threads, PercentileTable* t) {
  const std::size_t nq = t->quantities.size();
  const std::size_t n = v_c_unc.size();
  const int k1 = block.k0 + block.width;
  std::atomic<int> next{block.k0};
  auto work = [&] {
    std::vector<std::vector<double>> columns(nq, std::vector<double>(n));
    std::vector<double> scratch;
    for (int k; (k = next.fetch_add(1)) < k1;) {
      const auto u = static_cast<std::size_t>(k);
      std::int64_t not_closed = 0, failures = 0, fallbacks = 0, clipped = 0, inadequate = 0;
      std::int64_t false_closed = 0, missed_closed = 0, unread = 0;
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t q = 0; q < nq; ++q) {
          const double x = block.value(i, k, t->quantities[q].field);
          columns[q][i] = t->quantities[q].relative ? x / v_c_unc[i] : x;
        }
        const std::uint8_t f = block.flag(i, k);
        not_closed += (f & record_flag::kClosedInWindow) ? 0 : 1;
        failures += (f & record_flag::kFailure) ? 1 : 0;
        fallbacks += (f & record_flag::kFallback) ? 1 : 0;
        clipped += (f & record_flag::kClipped) ? 1 : 0;
        inadequate += (f & record_flag::kModelInadequate) ? 1 : 0;
        false_closed += (f & record_flag::kFalseClosed) ? 1 : 0;
        missed_closed += (f & record_flag::kMissedClosed) ? 1 : 0;
        unread += (f & record_flag::kClosedUnread) ? 1 : 0;
      }
      for (std::size_t q = 0; q < nq; ++q) t->bands[u * nq + q] = percentiles(columns[q], &scratch);
      t->not_closed[u] = not_closed, t->failures[u] = failures, t->fallbacks[u] = fallbacks, t->clipped[u] = clipped;
      t->model_inadequate[u] = inadequate;
      t->false_closed[u] = false_closed, t->missed_closed[u] = missed_closed, t->closed_unread[u] = unread;
    }
  };
  const int workers = std::max(1, std::min(threads, block.width));
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (std::thread& th : pool) th.join();
}

}  // namespace

std::string summarise_records(const RecordLayout& layout, std::span<const std::uint64_t> devices,
                              const RecordSource& source, int threads, std::size_t memory_budget, RecordSummary* out) {
  const std::size_t n = devices.size();
  constexpr std::size_t kNone = ~std::size_t{0};
  // Device d's slot: its place in `devices` (d itself when the list is 0..n−1, the usual case).
  const bool identity = n == 0 || devices.back() == n - 1;
  auto slot_of = [&](std::uint64_t device) -> std::size_t {
    if (identity) return device < n ? static_cast<std::size_t>(device) : kNone;
    const auto it = std::lower_bound(devices.begin(), devices.end(), device);
    return it != devices.end() && *it == device ? static_cast<std::size_t>(it - devices.begin()) : kNone;
  };
  RecordSummary s;
  PercentileTable& t = s.table;
  t.quantities = percentile_quantities(layout);
  t.operations = layout.operations;
  t.devices = n;
  const int K = layout.operations;
  const auto K_size = static_cast<std::size_t>(std::max(0, K));
  t.bands.resize(K_size * t.quantities.size());
  t.not_closed.assign(K_size, 0);
  t.failures.assign(K_size, 0);
  t.fallbacks.assign(K_size, 0);
  t.clipped.assign(K_size, 0);
  t.model_inadequate.assign(K_size, 0);
  t.false_closed.assign(K_size, 0);
  t.missed_closed.assign(K_size, 0);
  t.closed_unread.assign(K_size, 0);
  if (K <= 0 || n == 0)
    return "no records to summarise (" + std::to_string(n) + " devices, " + std::to_string(K) + " operations)";

  // As many operations per pass as the budget allows, the passes balanced.
  const auto fields = static_cast<std::size_t>(layout.fields());
  const std::size_t per_operation = n * (fields * sizeof(float) + 1);
  const int widest = static_cast<int>(std::clamp<std::size_t>(memory_budget / per_operation, 1, K_size));
  const int passes = (K + widest - 1) / widest;
  const int width = (K + passes - 1) / passes;

  Block block;
  block.fields = static_cast<int>(fields);
  block.values.resize(n * static_cast<std::size_t>(width) * fields);
  block.flags.resize(n * static_cast<std::size_t>(width));
  std::vector<double> v_c_unc(n);
  std::vector<std::uint8_t> seen(n);
  WorstTracker worst_nrmse, worst_t_c;
  for (int pass = 0; pass < passes; ++pass) {
    block.k0 = pass * width;
    block.width = std::min(K, block.k0 + width) - block.k0;
    std::fill(seen.begin(), seen.end(), std::uint8_t{0});
    std::string problem;
    const std::string e = source.visit([&](const DeviceRecord& r) {
      if (!problem.empty()) return;
      const std::size_t i = slot_of(r.device);
      if (i == kNone) {
        problem = "device " + std::to_string(r.device) + " is not one of the " + std::to_string(n) + " devices summarised";
        return;
      }
      if (seen[i] != 0) {
        problem = "device " + std::to_string(r.device) + " is recorded twice";
        return;
      }
      if (!r.fits(layout)) {
        problem = "the record of device " + std::to_string(r.device) + " has another layout";
        return;
      }
      seen[i] = 1;
      const auto row0 = static_cast<std::size_t>(block.k0);
      const auto w = static_cast<std::size_t>(block.width);
      std::copy_n(r.values.begin() + static_cast<std::ptrdiff_t>(row0 * fields), w * fields,
                  block.values.begin() + static_cast<std::ptrdiff_t>(i * w * fields));
      std::copy_n(r.flags.begin() + static_cast<std::ptrdiff_t>(row0), w,
                  block.flags.begin() + static_cast<std::ptrdiff_t>(i * w));
      if (pass == 0) {
        v_c_unc[i] = r.v_c_uncontrolled;
        worst_nrmse.offer(r.device, static_cast<double>(r.value(layout, K - 1, kFieldNrmseZ)), r.z_last);
        worst_t_c.offer(r.device, std::fabs(static_cast<double>(r.value(layout, K - 1, kFieldTcError))), r.z_last);
      }
    });
    if (!e.empty()) return e;
    if (!problem.empty()) return problem;
    const auto missing = std::find(seen.begin(), seen.end(), std::uint8_t{0});
    if (missing != seen.end())
      return "device " + std::to_string(devices[static_cast<std::size_t>(missing - seen.begin())]) + " has no record";
    tabulate(block, v_c_unc, threads, &t);
  }

  s.worst_nrmse = worst_nrmse.worst;
  s.worst_nrmse_z_last = std::move(worst_nrmse.z_last);
  s.worst_t_c = worst_t_c.worst;
  s.worst_t_c_z_last = std::move(worst_t_c.z_last);
  double sum = 0.0;
  std::uint64_t finite = 0;
  for (double v : v_c_unc)  // in device order: the same bits however the source is ordered
    if (std::isfinite(v)) sum += v, ++finite;
  s.mean_uncontrolled_v_c = finite > 0 ? sum / static_cast<double>(finite) : std::nan("");
  s.passes = passes;
  *out = std::move(s);
  return {};
}

std::string summarise_records(const RecordLayout& layout, const StrategyRecords& records, int threads,
                              std::size_t memory_budget, RecordSummary* out) {
  std::vector<std::uint64_t> devices;
  if (records.streamed) {
    devices.resize(records.present.size());
    std::iota(devices.begin(), devices.end(), std::uint64_t{0});
    return summarise_records(layout, devices, RecordFiles(records.files, layout), threads, memory_budget, out);
  }
  for (const DeviceRecord& d : records.devices) devices.push_back(d.device);
  if (!std::is_sorted(devices.begin(), devices.end())) return "records in memory not in ascending device order";
  return summarise_records(layout, devices, RecordsInMemory(records.devices), threads, memory_budget, out);
}

PercentileTable percentile_table(const RecordLayout& layout, const StrategyRecords& records, int threads) {
  RecordSummary s;
  if (std::string e = summarise_records(layout, records, threads, kSummaryMemoryBudget, &s); !e.empty())
    throw std::invalid_argument("percentile_table: " + e);
  return std::move(s.table);
}

bool converged(const Percentiles& r) {
  // p10, p25, p50, p75, p90
  return std::fabs(r[2] - 1.0) <= kConvergedMedianTolerance && (r[4] - r[0]) < kConvergedBandWidth;
}

}  // namespace r2r
