// The operation history on disk: one JSON line per operation in segment files history/<first op>.jsonl of
// `segment_operations` lines each, the oldest deleted beyond `keep_segments` (a daemon lives for millions of
// operations on flash). Lines are appended and synced before the state file commits the operation, so after a
// crash the history holds every committed operation, perhaps one more (uncommitted) line, perhaps a torn one:
// open() cuts those two away, and nothing else. A history that holds more than one record after the state's
// count (the state file lost, or an older one put back) is refused: r2rd never deletes a record it once made
// durable (the daemon then refuses to start, or adopts the history on the operator's word).
//
// Every line carries a checksum of its record ("crc", the last member; docs/daemon.md), so a record whose
// bytes changed (a relabelled id among them) is told from an intact one. A line that is unreadable, fails its
// checksum, or is out of order is not what a crash leaves: its file is kept aside (history/quarantine/) and
// the intact records stay, in segments that are each contiguous. Operations missing between segments (a
// segment file lost) are reported.
//
// No file stays open between appends: an operator can remount the state directory read-only (the kernel
// refuses that while a file on it is open for writing), and a failed append (ENOSPC, EFBIG, EROFS, EIO) cuts the
// segment back to its last whole line, so that the daemon can retry the same operation later.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace r2r::daemon {

class DirectoryLock;

// One history line: the record's JSON with "crc":"<crc32 of the record's JSON without it, 8 hex digits>"
// appended as its last member, and a newline.
std::string encode_history_line(const nlohmann::json& record);
// A line (without its newline) back to the record, the checksum checked and removed. Lines of r2rd before
// checksums (no "crc" member) are read as they are. False with *why otherwise.
bool decode_history_line(std::string_view line, nlohmann::json* record, std::string* why);

// A segment's bytes line by line: the records that decode, whose k is at least `first_k` and follows the
// previous record's (a gap is allowed, going back is not), and the complete lines that do not. A last line
// without its newline is a torn append, not a damaged line.
struct SegmentScan {
  struct Good {
    std::int64_t k = 0;
    nlohmann::json record;
    std::uint64_t end_offset = 0;  // byte offset just after the line's newline
  };
  std::vector<Good> good;
  int bad = 0;
  int first_bad_line = 0;         // 1-based line number in the file
  std::int64_t bad_after = 0;     // the last good operation before the first bad line
  std::string first_bad_reason;
  int gaps = 0;                   // places where a good record does not follow the previous one
  bool torn_tail = false;
};
// floor: the last operation of the previous segment (a record at or below it is a duplicate of one there).
SegmentScan scan_history_segment(std::string_view text, std::int64_t first_k, std::int64_t floor = 0);

class HistoryStore {
 public:
  HistoryStore(std::string dir, int segment_operations, int keep_segments, bool fsync);
  HistoryStore(const HistoryStore&) = delete;
  HistoryStore& operator=(const HistoryStore&) = delete;

  // Writes only while the lock still holds this state directory (nullptr: not checked; unit tests).
  void guard(const DirectoryLock* lock) { lock_ = lock; }

  // The last operation of the history (0: none), read without changing anything. false with *why when a
  // segment cannot be read.
  bool stored_last(std::int64_t* last, std::string* why) const;

  // Reconciles the files with the committed operation count and loads the newest `memory` records into
  // *recent (oldest first). Warnings (cut lines, quarantined files, gaps) go to *notes. False with *why on an
  // I/O error, and when the history holds more than one record after `committed` (it would have to delete
  // them: see stored_last()).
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

  // A segment this r2rd's start found damaged and kept aside (status.history.quarantined).
  struct Quarantined {
    std::string file;     // the segment's name in the history
    std::string kept_as;  // the copy as it was, history/quarantine/<name>.<unix time>
    std::string what;     // what was wrong with it
    std::int64_t intact = 0;  // its intact records, which stay in the history
  };
  const std::vector<Quarantined>& quarantined() const { return quarantined_; }

 private:
  bool start_segment(std::int64_t first_k, std::string* why);
  // A segment with damaged lines or a gap inside: copied to history/quarantine/<name>.<unix time>, and its
  // intact records written back as contiguous segments. A note says where the copy is.
  bool quarantine(const std::string& name, std::int64_t first_k, const SegmentScan& scan,
                  std::vector<std::string>* notes, std::string* why);
  // Deletes the oldest segments whose records are all older than the newest keep_segments ×
  // segment_operations operations (by operation ids, not a file count: a quarantine that split a segment
  // does not make the retention delete more).
  void rotate(std::int64_t newest_first);

  std::string dir_;
  int segment_operations_;
  int keep_segments_;
  bool fsync_;
  const DirectoryLock* lock_ = nullptr;
  std::vector<Quarantined> quarantined_;
  std::string segment_;               // the segment appended to ("" until the first append or a gap)
  std::uint64_t segment_bytes_ = 0;   // its length up to the last whole, synced line
  int lines_in_segment_ = 0;
  std::int64_t last_ = 0;
};

}  // namespace r2r::daemon
