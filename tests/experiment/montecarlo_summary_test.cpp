// The summary of a strategy's records, streamed in passes: the same bits for any memory budget, thread count,
// visiting order and source (memory or record files), equal to the percentiles of each column computed by
// sorting, and a source that is not exactly the devices listed refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <random>
#include <vector>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "r2r/experiment/montecarlo_plan.hpp"
#include "r2r/experiment/montecarlo_runner.hpp"
#include "r2r/experiment/montecarlo_summary.hpp"
#include "r2r/experiment/record_store.hpp"

namespace r2r {
namespace {

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

RecordLayout layout() {
  RecordLayout l;
  l.operations = 23;
  l.samples = 5;
  l.adapted = {1, 2, 4};
  return l;
}

// Random records with NaN values, ties at the last operation and every flag.
std::vector<DeviceRecord> records(std::uint64_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<DeviceRecord> rs(n);
  const RecordLayout l = layout();
  for (std::uint64_t i = 0; i < n; ++i) {
    DeviceRecord& r = rs[i];
    r.resize(l);
    r.device = i;
    r.v_c_uncontrolled = i % 7 == 3 ? std::nan("") : 0.8 + 0.4 * static_cast<double>(u(rng));
    for (float& x : r.values) x = rng() % 9 == 0 ? kNaNf : u(rng);
    for (auto& f : r.flags) f = static_cast<std::uint8_t>(rng() % 32);
    for (float& z : r.z_last) z = u(rng);
  }
  // At the last operation every NRMSE_z and t_c error is finite in (−1, 1) except: two devices tie for the
  // worst NRMSE_z, three have no t_c (NaN ranks first).
  const int last = l.operations - 1;
  for (DeviceRecord& r : rs)
    for (int f : {kFieldNrmseZ, kFieldTcError}) r.values[static_cast<std::size_t>(last * l.fields() + f)] = u(rng);
  if (n < 12) return rs;
  rs[5].values[static_cast<std::size_t>(last * l.fields() + kFieldNrmseZ)] = 7.0f;
  rs[2].values[static_cast<std::size_t>(last * l.fields() + kFieldNrmseZ)] = 7.0f;
  for (std::uint64_t i : {9u, 4u, 11u}) rs[i].values[static_cast<std::size_t>(last * l.fields() + kFieldTcError)] = kNaNf;
  return rs;
}

std::vector<std::uint64_t> first(std::uint64_t n) {
  std::vector<std::uint64_t> d(n);
  std::iota(d.begin(), d.end(), std::uint64_t{0});
  return d;
}

void expect_same(const RecordSummary& a, const RecordSummary& b) {
  ASSERT_EQ(a.table.bands.size(), b.table.bands.size());
  // Bit for bit, +inf and NaN included.
  EXPECT_EQ(std::memcmp(a.table.bands.data(), b.table.bands.data(), a.table.bands.size() * sizeof(Percentiles)), 0);
  EXPECT_EQ(a.table.not_closed, b.table.not_closed);
  EXPECT_EQ(a.table.failures, b.table.failures);
  EXPECT_EQ(a.table.fallbacks, b.table.fallbacks);
  EXPECT_EQ(a.table.clipped, b.table.clipped);
  EXPECT_EQ(a.table.model_inadequate, b.table.model_inadequate);
  EXPECT_EQ(a.worst_nrmse.device, b.worst_nrmse.device);
  EXPECT_EQ(a.worst_t_c.device, b.worst_t_c.device);
  EXPECT_EQ(a.worst_nrmse_z_last, b.worst_nrmse_z_last);
  EXPECT_EQ(a.worst_t_c_z_last, b.worst_t_c_z_last);
  EXPECT_EQ(a.mean_uncontrolled_v_c, b.mean_uncontrolled_v_c);
}

TEST(RecordSummary, EqualsSortedColumnsAndCounts) {
  const RecordLayout l = layout();
  const auto rs = records(40, 1);
  const RecordsInMemory source(rs);
  RecordSummary s;
  ASSERT_EQ(summarise_records(l, first(rs.size()), source, 1, kSummaryMemoryBudget, &s), "");
  EXPECT_EQ(s.passes, 1);
  ASSERT_EQ(s.table.quantities.size(), 6u + l.adapted.size());
  for (int k = 0; k < l.operations; ++k) {
    for (std::size_t q = 0; q < s.table.quantities.size(); ++q) {
      const Quantity& quantity = s.table.quantities[q];
      std::vector<double> column;
      for (const DeviceRecord& r : rs) {
        const double x = r.value(l, k, quantity.field);
        const double y = quantity.relative ? x / r.v_c_uncontrolled : x;
        column.push_back(std::isnan(y) ? INFINITY : y);
      }
      std::sort(column.begin(), column.end());
      for (std::size_t level = 0; level < kPercentileLevels.size(); ++level)
        EXPECT_EQ(s.table.at(k, q)[level], quantile_type7(column, kPercentileLevels[level])) << k << " " << quantity.name;
    }
    std::int64_t failures = 0, open = 0, inadequate = 0;
    for (const DeviceRecord& r : rs) {
      failures += (r.flags[static_cast<std::size_t>(k)] & record_flag::kFailure) != 0;
      open += (r.flags[static_cast<std::size_t>(k)] & record_flag::kClosedInWindow) == 0;
      inadequate += (r.flags[static_cast<std::size_t>(k)] & record_flag::kModelInadequate) != 0;
    }
    EXPECT_EQ(s.table.failures[static_cast<std::size_t>(k)], failures);
    EXPECT_EQ(s.table.not_closed[static_cast<std::size_t>(k)], open);
    EXPECT_EQ(s.table.model_inadequate[static_cast<std::size_t>(k)], inadequate);
  }
  // Ties go to the lowest index; a missing t_c (NaN) is the worst.
  EXPECT_EQ(s.worst_nrmse.device, 2u);
  EXPECT_EQ(s.worst_nrmse.value, 7.0);
  EXPECT_EQ(s.worst_nrmse_z_last, rs[2].z_last);
  EXPECT_EQ(s.worst_t_c.device, 4u);
  EXPECT_TRUE(std::isnan(s.worst_t_c.value));
  EXPECT_EQ(s.worst_t_c_z_last, rs[4].z_last);
  double sum = 0.0;
  int finite = 0;
  for (const DeviceRecord& r : rs)
    if (std::isfinite(r.v_c_uncontrolled)) sum += r.v_c_uncontrolled, ++finite;
  EXPECT_EQ(s.mean_uncontrolled_v_c, sum / finite);
}

TEST(RecordSummary, SameBitsForAnyBudgetThreadsOrderAndSource) {
  const RecordLayout l = layout();
  const auto rs = records(37, 2);
  RecordSummary one;
  ASSERT_EQ(summarise_records(l, first(rs.size()), RecordsInMemory(rs), 1, kSummaryMemoryBudget, &one), "");
  const std::size_t per_operation = rs.size() * (static_cast<std::size_t>(l.fields()) * sizeof(float) + 1);
  for (std::size_t operations : {1, 2, 5, 22}) {
    RecordSummary s;
    ASSERT_EQ(summarise_records(l, first(rs.size()), RecordsInMemory(rs), 3, operations * per_operation, &s), "");
    EXPECT_EQ(s.passes, (l.operations + static_cast<int>(operations) - 1) / static_cast<int>(operations));
    expect_same(one, s);
  }
  auto shuffled = rs;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937_64(3));
  RecordSummary s;
  ASSERT_EQ(summarise_records(l, first(rs.size()), RecordsInMemory(shuffled), 2, 3 * per_operation, &s), "");
  expect_same(one, s);

  // The same records in chunk files of two shards.
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "record_summary_files";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::vector<std::filesystem::path> files;
  for (std::uint64_t shard = 0; shard < 2; ++shard) {
    std::vector<const DeviceRecord*> p;
    for (const DeviceRecord& r : rs)
      if (r.device % 2 == shard) p.push_back(&r);
    files.push_back(dir / ("chunk-" + std::to_string(shard) + ".rec"));
    ASSERT_EQ(write_file_atomically(files.back(), encode_chunk(1, "x", 0, {shard, 2}, l, p)), "");
  }
  ASSERT_EQ(summarise_records(l, first(rs.size()), RecordFiles(files, l), 2, 4 * per_operation, &s), "");
  expect_same(one, s);
  // A file of another layout is refused by name.
  RecordLayout other = l;
  other.adapted = {1};
  const std::string e = summarise_records(other, first(rs.size()), RecordFiles(files, other), 1, kSummaryMemoryBudget, &s);
  EXPECT_NE(e.find(files.front().string()), std::string::npos) << e;
  std::filesystem::remove_all(dir);
}

TEST(RecordSummary, ASelectionOfDevicesIsSummarisedLikeTheSameRecordsNumberedFromZero) {
  const RecordLayout l = layout();
  auto selected = records(5, 6);
  const std::vector<std::uint64_t> devices{2, 3, 9, 14, 40};
  auto renumbered = selected;
  for (std::size_t k = 0; k < devices.size(); ++k) selected[k].device = devices[k];
  RecordSummary a, b;
  ASSERT_EQ(summarise_records(l, devices, RecordsInMemory(selected), 1, kSummaryMemoryBudget, &a), "");
  ASSERT_EQ(summarise_records(l, first(5), RecordsInMemory(renumbered), 1, kSummaryMemoryBudget, &b), "");
  EXPECT_EQ(a.table.devices, 5u);
  EXPECT_EQ(a.worst_nrmse.device, devices[static_cast<std::size_t>(b.worst_nrmse.device)]);
  EXPECT_EQ(a.worst_t_c.device, devices[static_cast<std::size_t>(b.worst_t_c.device)]);
  b.worst_nrmse.device = a.worst_nrmse.device, b.worst_t_c.device = a.worst_t_c.device;
  expect_same(a, b);
  selected[1].device = 4;
  EXPECT_EQ(summarise_records(l, devices, RecordsInMemory(selected), 1, kSummaryMemoryBudget, &a),
            "device 4 is not one of the 5 devices summarised");
}

TEST(RecordSummary, RefusesMissingDuplicateAndForeignDevices) {
  const RecordLayout l = layout();
  auto rs = records(6, 4);
  RecordSummary s;
  EXPECT_EQ(summarise_records(l, first(7), RecordsInMemory(rs), 1, kSummaryMemoryBudget, &s), "device 6 has no record");
  EXPECT_EQ(summarise_records(l, first(5), RecordsInMemory(rs), 1, kSummaryMemoryBudget, &s),
            "device 5 is not one of the 5 devices summarised");
  rs[3].device = 1;
  EXPECT_EQ(summarise_records(l, first(6), RecordsInMemory(rs), 1, kSummaryMemoryBudget, &s), "device 1 is recorded twice");
  rs[3].device = 3;
  rs[4].flags.pop_back();
  EXPECT_EQ(summarise_records(l, first(6), RecordsInMemory(rs), 1, kSummaryMemoryBudget, &s),
            "the record of device 4 has another layout");
}

// The runner streams: with keep_records off no record stays in memory once its chunk file is written, the files
// of every chunk are listed, and their summary is the one of the records kept in memory, bit for bit.
TEST(RecordSummary, StreamedRunnerRecordsSummariseLikeRecordsKeptInMemory) {
  Config c;
  StrategySpec spec;  // nelder_mead
  PluginLoad found = find_strategy("nelder_mead", {R2R_TEST_PLUGIN_DIR});
  ASSERT_TRUE(found.ok()) << found.error.message;
  RunnerStrategy st{{"r2r_im", spec}, *found.plugin, record_layout(c, spec, 12), 77};
  RunnerOptions o;
  o.settings.devices = 7;
  o.settings.operations = 12;
  o.settings.seed = 3;
  o.settings.chunk_devices = 3;
  o.threads = 2;
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "streamed_runner";
  std::filesystem::remove_all(dir);
  std::vector<StrategyRecords> kept, streamed;
  o.records_dir = dir / "kept";
  ASSERT_TRUE(run_montecarlo(c, {st}, o, &kept).complete);
  o.records_dir = dir / "streamed";
  o.keep_records = false;
  ASSERT_TRUE(run_montecarlo(c, {st}, o, &streamed).complete);
  ASSERT_TRUE(streamed[0].streamed);
  EXPECT_EQ(streamed[0].count_present(), 7u);
  ASSERT_EQ(streamed[0].files.size(), 3u);  // chunks of 3, 3 and 1 devices
  EXPECT_EQ(streamed[0].files[2].filename(), "chunk-000002.rec");
  for (const DeviceRecord& r : streamed[0].devices) EXPECT_TRUE(r.values.empty() && r.z_last.empty() && r.flags.empty());
  EXPECT_FALSE(kept[0].streamed);
  EXPECT_EQ(kept[0].devices[6].values.size(), static_cast<std::size_t>(12 * st.layout.fields()));
  RecordSummary a, b, c2;
  ASSERT_EQ(summarise_records(st.layout, kept[0], 2, kSummaryMemoryBudget, &a), "");
  ASSERT_EQ(summarise_records(st.layout, streamed[0], 1, 1, &b), "");
  EXPECT_EQ(b.passes, 12);
  expect_same(a, b);
  // Resumed: the chunk files are checked and listed, not loaded.
  o.resume = true;
  ASSERT_TRUE(run_montecarlo(c, {st}, o, &streamed).complete);
  EXPECT_EQ(streamed[0].files.size(), 3u);
  for (const DeviceRecord& r : streamed[0].devices) EXPECT_TRUE(r.values.empty());
  ASSERT_EQ(summarise_records(st.layout, streamed[0], 2, kSummaryMemoryBudget, &c2), "");
  expect_same(a, c2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace r2r
