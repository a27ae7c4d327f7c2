#include "r2r/experiment/record_source.hpp"

#include "r2r/experiment/record_store.hpp"

namespace r2r {

std::string RecordsInMemory::visit(const std::function<void(const DeviceRecord&)>& fn) const {
  for (const DeviceRecord& r : records_) fn(r);
  return {};
}

std::string RecordFiles::visit(const std::function<void(const DeviceRecord&)>& fn) const {
  std::string bytes;
  ChunkFile chunk;
  for (const std::filesystem::path& file : files_) {
    if (std::string e = read_whole_file(file, &bytes); !e.empty()) return e;
    if (std::string e = decode_chunk(bytes, file.string(), &chunk); !e.empty()) return e;
    if (!(chunk.layout == layout_)) return "record file " + file.string() + ": another record layout than this run";
    for (const DeviceRecord& r : chunk.records) fn(r);
  }
  return {};
}

}  // namespace r2r
