// Where the per-device records of one strategy come from when they are summarised: records in memory, or the
// record files of a run, decoded one file at a time (a full run of case study §9 holds ~0.3 GB of records per
// strategy, more than the summary keeps in memory). The summary reads its source in passes, each visiting every
// record once.
#pragma once

#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "r2r/experiment/device_record.hpp"

namespace r2r {

class RecordSource {
 public:
  RecordSource() = default;
  RecordSource(const RecordSource&) = delete;
  RecordSource& operator=(const RecordSource&) = delete;
  virtual ~RecordSource() = default;

  // Calls `fn` once for every record, in the source's order. "" or what went wrong (a file that cannot be read,
  // is corrupt, or holds another layout), naming the file; `fn` may then have seen part of the records.
  virtual std::string visit(const std::function<void(const DeviceRecord&)>& fn) const = 0;
};

// Records held by the caller.
class RecordsInMemory final : public RecordSource {
 public:
  explicit RecordsInMemory(std::span<const DeviceRecord> records) : records_(records) {}
  std::string visit(const std::function<void(const DeviceRecord&)>& fn) const override;

 private:
  std::span<const DeviceRecord> records_;
};

// Chunk files of one strategy (record_store.hpp), already checked to belong to the run; every record must fit
// `layout`. One file's bytes and records are in memory at a time (~3.6 MB for 100 devices × 600 operations).
class RecordFiles final : public RecordSource {
 public:
  RecordFiles(std::vector<std::filesystem::path> files, RecordLayout layout)
      : files_(std::move(files)), layout_(std::move(layout)) {}
  std::string visit(const std::function<void(const DeviceRecord&)>& fn) const override;

 private:
  std::vector<std::filesystem::path> files_;
  RecordLayout layout_;
};

}  // namespace r2r
