// The Monte Carlo's record files: one per strategy, checkpoint chunk and shard, holding the DeviceRecords of
// that chunk's devices. They are the checkpoints (resume skips every chunk whose file is complete) and the unit
// of exchange between machines (merge combines the files of all shards).
//
// Format (version 1, little-endian, fixed-width):
//   "R2RMCREC" | u32 version | u64 run fingerprint | u32 label length, label bytes | u64 chunk |
//   u64 shard index | u64 shard count | u32 operations | u32 samples | u32 fields | u32 adapted count,
//   u32 adapted[] | u64 device count | per device: u64 index, f64 v_c_uncontrolled, f64 theta_true[9],
//   f32 values[operations × fields], u8 flags[operations], f32 z_last[samples] | u64 FNV-1a 64 of all before.
// Written atomically (DIR/.NAME.tmp, fsync, rename, fsync DIR): a file that exists is complete.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "r2r/experiment/device_record.hpp"
#include "r2r/experiment/montecarlo_plan.hpp"

namespace r2r {

// 2: θ_true holds θ1..θ10 (the extended model of §11).
inline constexpr std::uint32_t kRecordFormatVersion = 2;

struct ChunkFile {
  std::uint64_t fingerprint = 0;  // run_fingerprint of the strategy's run
  std::string label;              // the strategy's label
  std::uint64_t chunk = 0;
  Shard shard;
  RecordLayout layout;
  std::vector<DeviceRecord> records;  // ascending device index
};

// "chunk-000012.rec" for shard 0/1, else "chunk-000012.shard-3-of-8.rec".
std::string chunk_file_name(std::uint64_t chunk, const Shard& shard);

// The bytes of a record file; records must fit `layout`.
std::string encode_chunk(std::uint64_t fingerprint, const std::string& label, std::uint64_t chunk, const Shard& shard,
                         const RecordLayout& layout, std::span<const DeviceRecord* const> records);
// Parses and verifies (magic, version, sizes, checksum). The error names `file_name` and what is wrong with it.
std::string decode_chunk(std::string_view bytes, const std::string& file_name, ChunkFile* out);

// Whole-file helpers: "" on success, else the error naming the file and the system's reason.
std::string read_whole_file(const std::filesystem::path& file, std::string* out);
std::string write_file_atomically(const std::filesystem::path& file, std::string_view bytes);

}  // namespace r2r
