// The Monte Carlo record files: round trip, and every kind of damage refused with the file's name.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "r2r/experiment/montecarlo_plan.hpp"
#include "r2r/experiment/record_store.hpp"

namespace r2r {
namespace {

RecordLayout layout() {
  RecordLayout l;
  l.operations = 3;
  l.samples = 4;
  l.adapted = {1, 2, 3, 4, 5, 6};
  return l;
}

DeviceRecord record(std::uint64_t device) {
  DeviceRecord r;
  r.resize(layout());
  r.device = device;
  r.v_c_uncontrolled = 0.9 + 0.01 * static_cast<double>(device);
  for (int j = 1; j <= 9; ++j) r.theta_true(j) = j * 1.5 + static_cast<double>(device);
  for (std::size_t k = 0; k < r.values.size(); ++k) r.values[k] = static_cast<float>(k) * 0.25f + static_cast<float>(device);
  r.values[1] = std::numeric_limits<float>::quiet_NaN();  // a missing value survives
  for (std::size_t k = 0; k < r.flags.size(); ++k) r.flags[k] = static_cast<std::uint8_t>(k + device);
  for (std::size_t k = 0; k < r.z_last.size(); ++k) r.z_last[k] = 1e-3f - static_cast<float>(k) * 1e-4f;
  return r;
}

std::string encoded(const std::vector<DeviceRecord>& rs, Shard shard = {}) {
  std::vector<const DeviceRecord*> p;
  for (const auto& r : rs) p.push_back(&r);
  return encode_chunk(0x1234, "r2r_im", 7, shard, layout(), p);
}

TEST(RecordStore, RoundTrip) {
  const std::vector<DeviceRecord> rs{record(70), record(72)};
  ChunkFile f;
  ASSERT_EQ(decode_chunk(encoded(rs, {1, 2}), "x.rec", &f), "");
  EXPECT_EQ(f.fingerprint, 0x1234u);
  EXPECT_EQ(f.label, "r2r_im");
  EXPECT_EQ(f.chunk, 7u);
  EXPECT_EQ(f.shard, (Shard{1, 2}));
  EXPECT_EQ(f.layout, layout());
  ASSERT_EQ(f.records.size(), 2u);
  for (std::size_t d = 0; d < 2; ++d) {
    EXPECT_EQ(f.records[d].device, rs[d].device);
    EXPECT_EQ(f.records[d].v_c_uncontrolled, rs[d].v_c_uncontrolled);
    EXPECT_EQ(f.records[d].theta_true.v, rs[d].theta_true.v);
    EXPECT_EQ(f.records[d].flags, rs[d].flags);
    EXPECT_EQ(f.records[d].z_last, rs[d].z_last);
    ASSERT_EQ(f.records[d].values.size(), rs[d].values.size());
    EXPECT_TRUE(std::isnan(f.records[d].values[1]));
    for (std::size_t k = 2; k < rs[d].values.size(); ++k) EXPECT_EQ(f.records[d].values[k], rs[d].values[k]);
  }
}

TEST(RecordStore, DamageIsRefusedWithTheFileName) {
  const std::string good = encoded({record(1)});
  ChunkFile f;
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x10;
  const std::string e1 = decode_chunk(flipped, "/d/chunk-000001.rec", &f);
  EXPECT_NE(e1.find("/d/chunk-000001.rec"), std::string::npos) << e1;
  EXPECT_NE(e1.find("checksum"), std::string::npos) << e1;
  const std::string e2 = decode_chunk(good.substr(0, good.size() - 9), "t.rec", &f);
  EXPECT_NE(e2.find("checksum"), std::string::npos) << e2;
  const std::string e3 = decode_chunk("hello, this is not a record file at all", "n.rec", &f);
  EXPECT_NE(e3.find("not a Monte Carlo record file"), std::string::npos) << e3;
  std::string other_version = good;
  other_version[8] = 9;  // the u32 version after the magic
  const std::string e4 = decode_chunk(other_version, "v.rec", &f);
  EXPECT_NE(e4.find("format version 9"), std::string::npos) << e4;
}

TEST(RecordStore, AtomicWriteAndRead) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "r2r-record-store-test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string bytes = encoded({record(3)});
  ASSERT_EQ(write_file_atomically(dir / "c.rec", bytes), "");
  EXPECT_FALSE(std::filesystem::exists(dir / ".c.rec.tmp")) << "the temporary is renamed away";
  std::string back;
  ASSERT_EQ(read_whole_file(dir / "c.rec", &back), "");
  EXPECT_EQ(back, bytes);
  EXPECT_NE(read_whole_file(dir / "missing.rec", &back).find("missing.rec"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(MonteCarloPlan, ChunksAndShardsPartitionTheDevices) {
  MonteCarloSettings s;
  s.devices = 23;
  s.chunk_devices = 5;
  EXPECT_EQ(chunk_count(s), 5u);
  EXPECT_EQ(chunk_devices(s, 4, {}), (std::vector<std::uint64_t>{20, 21, 22}));
  std::vector<int> seen(23, 0);
  for (std::uint64_t k = 0; k < 3; ++k)
    for (std::uint64_t c = 0; c < chunk_count(s); ++c)
      for (std::uint64_t i : chunk_devices(s, c, {k, 3})) {
        EXPECT_EQ(i % 3, k);
        ++seen[static_cast<std::size_t>(i)];
      }
  for (int n : seen) EXPECT_EQ(n, 1);
  Shard sh;
  EXPECT_EQ(parse_shard("2/8", &sh), "");
  EXPECT_EQ(sh, (Shard{2, 8}));
  EXPECT_NE(parse_shard("8/8", &sh), "");
  EXPECT_NE(parse_shard("1/0", &sh), "");
  EXPECT_NE(parse_shard("x/2", &sh), "");
  EXPECT_NE(parse_shard("/2", &sh), "");
  EXPECT_EQ(chunk_file_name(12, {}), "chunk-000012.rec");
  EXPECT_EQ(chunk_file_name(12, {3, 8}), "chunk-000012.shard-3-of-8.rec");
}

}  // namespace
}  // namespace r2r
