// How the N devices of a Monte Carlo are cut into checkpoint chunks and shards, and the fingerprint that ties a
// record file to the run it belongs to.
//
// Chunk c holds devices [c·C, min((c + 1)·C, N)) (C = chunk_devices); shard k/n keeps the devices i ≡ k (mod n)
// of every chunk. One record file per strategy, chunk and shard; a single machine is shard 0/1.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "r2r/config/config.hpp"
#include "r2r/experiment/device_record.hpp"
#include "r2r/experiment/montecarlo_settings.hpp"

namespace r2r {

struct Shard {
  std::uint64_t index = 0;  // k
  std::uint64_t count = 1;  // n
  bool contains(std::uint64_t device) const { return device % count == index; }
  std::string str() const { return std::to_string(index) + "/" + std::to_string(count); }
  bool operator==(const Shard&) const = default;
};
// "k/n" with 0 ≤ k < n; "" on success, else why not.
std::string parse_shard(const std::string& text, Shard* out);

std::uint64_t chunk_count(const MonteCarloSettings& settings);
// The devices of chunk `chunk` that belong to `shard`, ascending (possibly none).
std::vector<std::uint64_t> chunk_devices(const MonteCarloSettings& settings, std::uint64_t chunk, const Shard& shard);

// Everything that determines a strategy's records, as text: the plant, timeline, mapping, supply, pull-in and
// geometry of the config; the strategy (label, id, plugin version, options, adapted set, bounds, step); S, K,
// N and the chunk size. Not the thread count, the shard or the output directory: they do not change a record.
std::string run_description(const Config& config, const MonteCarloSettings& settings,
                            const ExperimentStrategy& strategy, const std::string& plugin_version,
                            const RecordLayout& layout);
// FNV-1a 64 of run_description: what record files carry and resume and merge compare.
std::uint64_t run_fingerprint(const Config& config, const MonteCarloSettings& settings,
                              const ExperimentStrategy& strategy, const std::string& plugin_version,
                              const RecordLayout& layout);

// FNV-1a 64 (the record checksum and the fingerprint).
std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t hash = 0xcbf29ce484222325ULL);

}  // namespace r2r
