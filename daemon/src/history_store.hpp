// The operation history on disk: one JSON line per operation in segment files history/<first op>.jsonl of
// `segment_operations` lines each, the oldest deleted beyond `keep_segments` (a daemon lives for millions of
// operations on flash). Lines are appended and synced before the state file commits the operation, so after a
// crash the history holds every committed operation, perhaps one more (uncommitted) line, perhaps a torn one:
// open() cuts both away, so that the history always ends at the state's operation count. An unreadable line
// anywhere else is not what a crash leaves: that file is kept aside (history/quarantine/) and its readable
// records stay.
//
// No file stays open between appends: an operator can remount the state directory read-only (the kernel
// refuses that while a file on it is open for writing), and a failed append (ENOSPC, EROFS, EIO) cuts the
// segment back to its last whole line, so that the daemon can retry the same operation later.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace r2r::daemon {

class HistoryStore {
 public:
  HistoryStore(std::string dir, int segment_operations, int keep_segments, bool fsync);
  HistoryStore(const HistoryStore&) = delete;
  HistoryStore& operator=(const HistoryStore&) = delete;

  // Reconciles the files with the committed operation count and loads the newest `memory` records into
  // *recent (oldest first). Warnings (cut lines, gaps) go to *notes. False with *why on an I/O error.
  bool open(std::int64_t committed, int memory, std::deque<nlohmann::json>* recent, std::vector<std::string>* notes,
            std::string* why);

  // Appends the record of operation k (must follow the last one) and syncs it. On failure the segment is cut
  // back to its previous length (now, or before the next append if the cut itself failed) and last() stays.
  bool append(std::int64_t k, const nlohmann::json& record, std::string* why);

  std::int64_t last() const { return last_; }
  std::string dir() const { return dir_; }
  // Every stored record with first <= k <= last, oldest first (reads the segments; for `history` beyond memory).
  bool read_range(std::int64_t first, std::int64_t last, std::vector<nlohmann::json>* out, std::string* why) const;
  // Segment files present, oldest first.
  std::vector<std::string> segments() const;

 private:
  bool start_segment(std::int64_t first_k, std::string* why);
  // A segment with unreadable lines (not a torn last line): copied to history/quarantine/<name>.<unix time>,
  // and its readable records written back as contiguous segments. A note says where the copy is.
  bool quarantine(const std::string& name, std::int64_t first_k, std::vector<std::string>* notes, std::string* why);
  void rotate();

  std::string dir_;
  int segment_operations_;
  int keep_segments_;
  bool fsync_;
  std::string segment_;               // the segment appended to ("" until the first append or a gap)
  std::uint64_t segment_bytes_ = 0;   // its length up to the last whole, synced line
  int lines_in_segment_ = 0;
  std::int64_t last_ = 0;
};

}  // namespace r2r::daemon
