#include "r2r/experiment/montecarlo_summary.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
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

PercentileTable percentile_table(const RecordLayout& layout, const StrategyRecords& records, int threads) {
  PercentileTable t;
  t.quantities = percentile_quantities(layout);
  t.operations = layout.operations;
  t.devices = records.devices.size();
  const std::size_t nq = t.quantities.size();
  const auto K = static_cast<std::size_t>(layout.operations);
  t.bands.resize(K * nq);
  t.not_closed.assign(K, 0);
  t.failures.assign(K, 0);
  t.fallbacks.assign(K, 0);
  t.clipped.assign(K, 0);
  t.model_inadequate.assign(K, 0);

  std::atomic<std::size_t> next{0};
  auto work = [&] {
    std::vector<std::vector<double>> columns(nq, std::vector<double>(records.devices.size()));
    std::vector<double> scratch;
    for (std::size_t k; (k = next.fetch_add(1)) < K;) {
      std::int64_t not_closed = 0, failures = 0, fallbacks = 0, clipped = 0, inadequate = 0;
      for (std::size_t i = 0; i < records.devices.size(); ++i) {
        const DeviceRecord& d = records.devices[i];
        for (std::size_t q = 0; q < nq; ++q) {
          const double x = d.value(layout, static_cast<int>(k), t.quantities[q].field);
          columns[q][i] = t.quantities[q].relative ? x / d.v_c_uncontrolled : x;
        }
        const std::uint8_t f = d.flags[k];
        not_closed += (f & record_flag::kClosedInWindow) ? 0 : 1;
        failures += (f & record_flag::kFailure) ? 1 : 0;
        fallbacks += (f & record_flag::kFallback) ? 1 : 0;
        clipped += (f & record_flag::kClipped) ? 1 : 0;
        inadequate += (f & record_flag::kModelInadequate) ? 1 : 0;
      }
      for (std::size_t q = 0; q < nq; ++q) t.bands[k * nq + q] = percentiles(columns[q], &scratch);
      t.not_closed[k] = not_closed, t.failures[k] = failures, t.fallbacks[k] = fallbacks, t.clipped[k] = clipped;
      t.model_inadequate[k] = inadequate;
    }
  };
  const int n = std::max(1, std::min(threads, static_cast<int>(K)));
  std::vector<std::thread> pool;
  for (int w = 1; w < n; ++w) pool.emplace_back(work);
  work();
  for (std::thread& th : pool) th.join();
  return t;
}

namespace {

// Largest of `key` at the last operation, NaN ranked +∞, ties to the lowest index.
template <class Key>
WorstDevice worst_by(const StrategyRecords& records, Key key) {
  WorstDevice w;
  bool have = false;
  double best = 0.0;
  for (std::size_t i = 0; i < records.devices.size(); ++i) {
    const double v = key(records.devices[i]);
    const double rank = std::isnan(v) ? INFINITY : v;
    if (!have || rank > best) {
      have = true;
      best = rank;
      w.device = records.devices[i].device;
      w.value = v;
    }
  }
  return w;
}

}  // namespace

WorstDevice worst_by_nrmse_z(const RecordLayout& layout, const StrategyRecords& records) {
  return worst_by(records, [&](const DeviceRecord& d) {
    return static_cast<double>(d.value(layout, layout.operations - 1, kFieldNrmseZ));
  });
}

WorstDevice worst_by_t_c_error(const RecordLayout& layout, const StrategyRecords& records) {
  return worst_by(records, [&](const DeviceRecord& d) {
    return std::fabs(static_cast<double>(d.value(layout, layout.operations - 1, kFieldTcError)));
  });
}

double mean_uncontrolled_v_c(const StrategyRecords& records) {
  double sum = 0.0;
  std::uint64_t n = 0;
  for (const DeviceRecord& d : records.devices)
    if (std::isfinite(d.v_c_uncontrolled)) sum += d.v_c_uncontrolled, ++n;
  return n > 0 ? sum / static_cast<double>(n) : std::nan("");
}

bool converged(const Percentiles& r) {
  // p10, p25, p50, p75, p90
  return std::fabs(r[2] - 1.0) <= kConvergedMedianTolerance && (r[4] - r[0]) < kConvergedBandWidth;
}

}  // namespace r2r
