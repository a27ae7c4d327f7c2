#include "history_store.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "crc32.hpp"
#include "state_store.hpp"

namespace r2r::daemon {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr std::string_view kCrcMember = ",\"crc\":\"";
constexpr std::size_t kCrcTail = kCrcMember.size() + 8 + 2;  // ,"crc":" + 8 hex digits + "}

std::string segment_name(std::int64_t first_k) {
  char b[32];
  std::snprintf(b, sizeof b, "%012lld.jsonl", static_cast<long long>(first_k));
  return b;
}

bool is_segment(const std::string& name, std::int64_t* first_k) {
  if (name.size() != 18 || name.substr(12) != ".jsonl") return false;
  std::int64_t v = 0;
  for (int k = 0; k < 12; ++k) {
    if (name[static_cast<std::size_t>(k)] < '0' || name[static_cast<std::size_t>(k)] > '9') return false;
    v = v * 10 + (name[static_cast<std::size_t>(k)] - '0');
  }
  *first_k = v;
  return true;
}

std::int64_t first_of(const std::string& name) {
  std::int64_t k = 0;
  is_segment(name, &k);
  return k;
}

std::string hex8(std::uint32_t v) {
  char b[9];
  std::snprintf(b, sizeof b, "%08x", v);
  return b;
}

bool read_whole(const fs::path& p, std::string* text, std::string* why) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return *why = "cannot read " + p.string() + ": " + std::strerror(errno), false;
  std::stringstream ss;
  ss << in.rdbuf();
  *text = ss.str();
  return true;
}

bool record_id(const json& j, std::int64_t* k) {
  if (!j.is_object() || !j.contains("k") || !j["k"].is_number_integer()) return false;
  *k = j["k"].get<std::int64_t>();
  return true;
}

// The operations the good records of a scan cover, as runs of consecutive ids.
struct Run {
  std::int64_t first = 0, last = 0;
};
void add_runs(const SegmentScan& s, std::vector<Run>* runs) {
  for (const auto& g : s.good) {
    if (!runs->empty() && runs->back().last + 1 == g.k)
      runs->back().last = g.k;
    else
      runs->push_back({g.k, g.k});
  }
}

// What a segment holds, from a read-only pass over the history.
struct Survey {
  std::string name;
  std::int64_t floor = 0;  // the last operation before this segment
  bool damaged = false;    // lines to quarantine, or a gap inside
};

bool survey(const std::string& dir, const std::vector<std::string>& names, std::vector<Survey>* out,
            std::vector<Run>* runs, std::int64_t* last, std::string* why) {
  std::int64_t floor = 0;
  *last = 0;
  for (const std::string& name : names) {
    std::string text;
    if (!read_whole(fs::path(dir) / name, &text, why)) return false;
    const SegmentScan s = scan_history_segment(text, first_of(name), floor);
    out->push_back({name, floor, s.bad > 0 || s.gaps > 0});
    if (runs != nullptr) add_runs(s, runs);
    if (!s.good.empty()) floor = s.good.back().k;
  }
  *last = floor;
  return true;
}

}  // namespace

std::string encode_history_line(const json& record) {
  std::string text;
  if (record.is_object() && record.contains("crc")) {
    json copy = record;
    copy.erase("crc");
    text = copy.dump();
  } else {
    text = record.dump();
  }
  if (text.size() < 3 || text.front() != '{' || text.back() != '}') return text + "\n";  // not a record
  const std::string crc = hex8(crc32_of(text.data(), text.size()));
  text.pop_back();
  text += kCrcMember;
  text += crc;
  text += "\"}\n";
  return text;
}

bool decode_history_line(std::string_view line, json* record, std::string* why) {
  const auto hex = [](std::string_view h) {
    return h.size() == 8 && h.find_first_not_of("0123456789abcdef") == std::string_view::npos;
  };
  if (line.size() > kCrcTail && line.substr(line.size() - kCrcTail, kCrcMember.size()) == kCrcMember &&
      line.substr(line.size() - 2) == "\"}" && hex(line.substr(line.size() - 10, 8))) {
    std::string text(line.substr(0, line.size() - kCrcTail));
    text += '}';
    const std::string stored(line.substr(line.size() - 10, 8));
    const std::string computed = hex8(crc32_of(text.data(), text.size()));
    if (stored != computed)
      return *why = "checksum mismatch (stored " + stored + ", computed " + computed + ")", false;
    json j = json::parse(text, nullptr, false);
    std::int64_t k = 0;
    if (j.is_discarded() || !record_id(j, &k) || j.contains("crc"))
      return *why = "the checksum is right but the line is not an operation record", false;
    *record = std::move(j);
    return true;
  }
  // Ending like a checksum member without being one: the member itself is damaged.
  if (line.size() >= 12 && line.substr(line.size() - 2) == "\"}" && hex(line.substr(line.size() - 10, 8)) &&
      line.substr(line.size() - 12, 2) == ":\"")
    return *why = "its checksum member is damaged", false;
  json j = json::parse(line, nullptr, false);
  if (j.is_discarded()) return *why = "not JSON", false;
  if (j.is_object() && j.contains("crc")) return *why = "its checksum is not where r2rd writes it", false;
  std::int64_t k = 0;
  if (!record_id(j, &k)) return *why = "not an operation record (no integer k)", false;
  *record = std::move(j);  // a line of r2rd before checksums
  return true;
}

SegmentScan scan_history_segment(std::string_view text, std::int64_t first_k, std::int64_t floor) {
  SegmentScan s;
  std::int64_t last = std::max(first_k - 1, floor);
  std::size_t at = 0;
  int number = 0;
  while (at < text.size()) {
    const std::size_t nl = text.find('\n', at);
    if (nl == std::string_view::npos) {
      s.torn_tail = true;
      break;
    }
    ++number;
    const std::string_view line = text.substr(at, nl - at);
    at = nl + 1;
    json record;
    std::string why;
    std::int64_t k = 0;
    if (decode_history_line(line, &record, &why)) {
      record_id(record, &k);
      if (k <= last) why = "operation " + std::to_string(k) + " after operation " + std::to_string(last);
    }
    if (!why.empty()) {
      if (s.bad++ == 0) s.first_bad_line = number, s.bad_after = last, s.first_bad_reason = why;
      continue;
    }
    if (s.good.empty() ? k != first_k : k != s.good.back().k + 1) ++s.gaps;
    s.good.push_back({k, std::move(record), static_cast<std::uint64_t>(at)});
    last = k;
  }
  return s;
}

bool HistoryStore::quarantine(const std::string& name, std::int64_t first_k, const SegmentScan& scan,
                              std::vector<std::string>* notes, std::string* why) {
  const fs::path p = fs::path(dir_) / name;
  // The file is kept as it was, beside the history, for a person to look at; the history itself keeps every
  // intact record, in segments that are each contiguous (one per run of consecutive operations).
  std::error_code ec;
  const fs::path aside_dir = fs::path(dir_) / "quarantine";
  fs::create_directories(aside_dir, ec);
  const auto stamp = std::chrono::duration_cast<std::chrono::seconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
  const fs::path aside = aside_dir / (name + "." + std::to_string(stamp));
  fs::copy_file(p, aside, fs::copy_options::overwrite_existing, ec);
  if (ec) return *why = "cannot keep " + p.string() + " aside as " + aside.string() + ": " + ec.message(), false;
  if (fsync_ && !sync_directory(aside_dir.string(), why)) return false;
  struct Piece {
    std::int64_t first = 0, next = 0;
    std::string text;
  };
  std::vector<Piece> pieces;
  for (const auto& l : scan.good) {
    if (pieces.empty() || l.k != pieces.back().next) pieces.push_back({l.k, l.k, ""});
    pieces.back().text += encode_history_line(l.record);
    pieces.back().next = l.k + 1;
  }
  // The new files first, the one that replaces the damaged file last (or the damaged file's removal): a crash
  // in between leaves the damaged file whole, and the next start finds the new files' records repeated after
  // it, which are duplicates and go the same way. No intact record is ever only in the quarantine copy.
  bool kept_name = false;
  for (const Piece& r : pieces) {
    if (r.first == first_k) {
      kept_name = true;
      continue;
    }
    if (!write_file_atomically(dir_, segment_name(r.first), r.text, fsync_, why)) return false;
  }
  for (const Piece& r : pieces)
    if (r.first == first_k && !write_file_atomically(dir_, segment_name(r.first), r.text, fsync_, why)) return false;
  if (!kept_name) {
    fs::remove(p, ec);
    if (fsync_ && !sync_directory(dir_, why)) return false;
  }
  std::string what;
  if (scan.bad > 0)
    what = std::to_string(scan.bad) + " unreadable line" + (scan.bad == 1 ? "" : "s") + " (the first is line " +
           std::to_string(scan.first_bad_line) + ", after operation " + std::to_string(scan.bad_after) +
           ") [line " + std::to_string(scan.first_bad_line) + ": " + scan.first_bad_reason + "]";
  else if (scan.gaps > 0)
    what = "operations missing inside it (" +
            std::to_string(scan.gaps) + " gap" + (scan.gaps == 1 ? "" : "s") + ")";
  quarantined_.push_back({name, aside.string(), what, static_cast<std::int64_t>(scan.good.size())});
  notes->push_back("history: " + name + " had " + what + "; the file as it was is kept as " + aside.string() +
                   ", and its " + std::to_string(scan.good.size()) + " intact records stay in the history" +
                   (scan.torn_tail ? " (its torn last line is cut as after a crash)" : ""));
  return true;
}

HistoryStore::HistoryStore(std::string dir, int segment_operations, int keep_segments, bool fsync)
    : dir_(std::move(dir)), segment_operations_(segment_operations), keep_segments_(keep_segments), fsync_(fsync) {}

std::vector<std::string> HistoryStore::segments() const {
  std::vector<std::pair<std::int64_t, std::string>> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    std::int64_t k = 0;
    const std::string name = e.path().filename().string();
    if (is_segment(name, &k)) found.emplace_back(k, name);
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> names;
  for (auto& f : found) names.push_back(f.second);
  return names;
}

bool HistoryStore::stored_last(std::int64_t* last, std::string* why) const {
  std::vector<Survey> s;
  return survey(dir_, segments(), &s, nullptr, last, why);
}

bool HistoryStore::open(std::int64_t committed, int memory, std::deque<json>* recent,
                        std::vector<std::string>* notes, std::string* why) {
  std::error_code ec;
  if (fs::create_directories(dir_, ec))
    fs::permissions(dir_, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec, ec);
  if (ec) return *why = "cannot create " + dir_ + ": " + ec.message(), false;

  // First a pass that changes nothing: a history with more than one record after the committed count is not
  // what a crash leaves (the state file was lost or an older one put back), and reconciling it would delete
  // committed records.
  std::vector<Survey> surveyed;
  std::vector<Run> runs;
  std::int64_t stored = 0;
  if (!survey(dir_, segments(), &surveyed, &runs, &stored, why)) return false;
  if (stored > committed + 1)
    return *why = "the history in " + dir_ + " holds operations up to " + std::to_string(stored) +
                  " but the state commits " + std::to_string(committed) +
                  ": reconciling them would delete committed records",
           false;

  // Only a torn last line or one uncommitted record is what a crash leaves; a damaged line (unreadable, its
  // checksum wrong, out of order) anywhere is damage, and cutting the file there would delete every committed
  // record after it: such a file is quarantined instead. One at a time, oldest first, surveyed again after
  // each: a rewrite changes what the files after it repeat.
  for (std::size_t round = 0;; ++round) {
    const auto damaged = std::find_if(surveyed.begin(), surveyed.end(), [](const Survey& s) { return s.damaged; });
    if (damaged == surveyed.end()) break;
    if (round > 4 * surveyed.size() + 16)
      return *why = "history: " + damaged->name + " is still damaged after its quarantine", false;
    std::string text;
    const std::string name = damaged->name;
    if (!read_whole(fs::path(dir_) / name, &text, why)) return false;
    if (!quarantine(name, first_of(name), scan_history_segment(text, first_of(name), damaged->floor), notes, why))
      return false;
    surveyed.clear();
    runs.clear();
    if (!survey(dir_, segments(), &surveyed, &runs, &stored, why)) return false;
  }
  // Operations the history should hold and does not: a segment lost, or records quarantined.
  for (std::size_t k = 1; k < runs.size(); ++k)
    if (runs[k - 1].last + 1 <= std::min(committed, runs[k].first - 1))
      notes->push_back("history: operations " + std::to_string(runs[k - 1].last + 1) + ".." +
                       std::to_string(runs[k].first - 1) + " are missing (between operations " +
                       std::to_string(runs[k - 1].last) + " and " + std::to_string(runs[k].first) +
                       "): a segment file was removed, or their lines were damaged and quarantined");

  // A segment that starts after the committed count holds only the one uncommitted record (or nothing).
  std::vector<std::string> names = segments();
  while (!names.empty() && first_of(names.back()) > committed) {
    fs::remove(fs::path(dir_) / names.back(), ec);
    notes->push_back("history: removed " + names.back() + " (holding only the uncommitted operation " +
                     std::to_string(committed + 1) + ", which a crash left before the state committed it)");
    names.pop_back();
  }

  last_ = 0;
  lines_in_segment_ = 0;
  std::vector<std::vector<SegmentScan::Good>> loaded;  // newest segment first
  std::size_t have = 0;
  for (auto it = names.rbegin(); it != names.rend(); ++it) {
    const bool newest = it == names.rbegin();
    if (!newest && static_cast<int>(have) >= memory) break;
    const std::int64_t first = first_of(*it);
    const fs::path p = fs::path(dir_) / *it;
    std::string text;
    if (!read_whole(p, &text, why)) return false;
    SegmentScan scan = scan_history_segment(text, first);
    std::vector<SegmentScan::Good> lines = std::move(scan.good);
    if (newest) {
      // Cut what the state does not commit (one record at most, checked above) and a torn tail.
      std::size_t keep = lines.size();
      while (keep > 0 && lines[keep - 1].k > committed) --keep;
      const std::uint64_t size = keep == 0 ? 0 : lines[keep - 1].end_offset;
      if (text.size() != size) {
        if (::truncate(p.c_str(), static_cast<off_t>(size)) != 0)
          return *why = "cannot truncate " + p.string() + ": " + std::strerror(errno), false;
        notes->push_back("history: cut " + std::to_string(text.size() - size) +
                         " bytes of an uncommitted or torn record at the end of " + *it);
      }
      lines.resize(keep);
      last_ = lines.empty() ? first - 1 : lines.back().k;
      lines_in_segment_ = static_cast<int>(lines.size());
    }
    have += lines.size();
    loaded.push_back(std::move(lines));
  }
  if (last_ != committed && !names.empty())
    notes->push_back("history: the last stored operation is " + std::to_string(last_) + ", the state commits " +
                     std::to_string(committed) + " (the history has a gap; new records continue from " +
                     std::to_string(committed + 1) + ")");
  if (names.empty() && committed > 0)
    notes->push_back("history: no segments found for " + std::to_string(committed) + " committed operations");
  last_ = committed;

  recent->clear();
  for (auto it = loaded.rbegin(); it != loaded.rend(); ++it)
    for (auto& l : *it) recent->push_back(std::move(l.record));
  while (static_cast<int>(recent->size()) > memory) recent->pop_front();

  segment_.clear();
  segment_bytes_ = 0;
  if (!names.empty()) {
    // A gap (records lost from the segment) starts a new segment so that every file stays contiguous.
    if (first_of(names.back()) + lines_in_segment_ - 1 == committed) {
      segment_ = (fs::path(dir_) / names.back()).string();
      segment_bytes_ = fs::file_size(segment_, ec);
      if (ec) return *why = "cannot stat " + segment_ + ": " + ec.message(), false;
    }
  }
  return true;
}

bool HistoryStore::start_segment(std::int64_t first_k, std::string* why) {
  const std::string p = (fs::path(dir_) / segment_name(first_k)).string();
  const int fd = ::open(p.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0) return *why = "cannot create " + p + ": " + std::strerror(errno), false;
  ::close(fd);
  segment_ = p;
  segment_bytes_ = 0;
  lines_in_segment_ = 0;
  if (fsync_ && !sync_directory(dir_, why)) return false;
  rotate(first_k);
  return true;
}

void HistoryStore::rotate(std::int64_t newest_first) {
  const std::int64_t horizon =
      newest_first - static_cast<std::int64_t>(keep_segments_ - 1) * static_cast<std::int64_t>(segment_operations_);
  const std::vector<std::string> names = segments();
  std::error_code ec;
  // A segment goes when the one after it starts at or before the horizon: all its records are older.
  for (std::size_t k = 0; k + 1 < names.size() && first_of(names[k + 1]) <= horizon; ++k)
    fs::remove(fs::path(dir_) / names[k], ec);
}

bool HistoryStore::append(std::int64_t k, const json& record, std::string* why) {
  if (k != last_ + 1) return *why = "history: operation " + std::to_string(k) + " after " + std::to_string(last_), false;
  if (lock_ != nullptr && !lock_->still_ours(why)) return false;
  if (segment_.empty() || lines_in_segment_ >= segment_operations_)
    if (!start_segment(k, why)) return false;
  const int fd = ::open(segment_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd < 0) return *why = "cannot open " + segment_ + ": " + std::strerror(errno), false;
  const auto fail = [&](const char* what) {
    *why = std::string("history ") + what + " " + segment_ + ": " + std::strerror(errno);
    // No partial line stays behind: cut back to the last whole line (a failed cut is redone before the next
    // write, below; open() cuts a torn tail too).
    if (::ftruncate(fd, static_cast<off_t>(segment_bytes_)) != 0) *why += " (and the cut back failed)";
    ::close(fd);
    return false;
  };
  struct stat st {};
  if (::fstat(fd, &st) != 0) return fail("fstat");
  if (static_cast<std::uint64_t>(st.st_size) != segment_bytes_ &&
      ::ftruncate(fd, static_cast<off_t>(segment_bytes_)) != 0)
    return fail("cut back of a torn line in");
  const std::string line = encode_history_line(record);
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n == 0) errno = ENOSPC;  // a regular file writes nothing only when there is no room
    if (n <= 0) return fail("write to");
    done += static_cast<std::size_t>(n);
  }
  if (fsync_ && ::fdatasync(fd) != 0) return fail("fdatasync of");
  if (::close(fd) != 0) {
    *why = std::string("history close of ") + segment_ + ": " + std::strerror(errno);
    if (::truncate(segment_.c_str(), static_cast<off_t>(segment_bytes_)) != 0) *why += " (and the cut back failed)";
    return false;
  }
  segment_bytes_ += line.size();
  ++lines_in_segment_;
  last_ = k;
  return true;
}

bool HistoryStore::read_range(std::int64_t first, std::int64_t last, std::vector<json>* out, std::string* why) const {
  out->clear();
  for (const std::string& name : segments()) {
    const std::int64_t seg_first = first_of(name);
    if (seg_first > last) break;
    std::string text;
    if (!read_whole(fs::path(dir_) / name, &text, why)) continue;  // rotated away meanwhile
    for (auto& l : scan_history_segment(text, seg_first).good)
      if (l.k >= first && l.k <= last) out->push_back(std::move(l.record));
  }
  return true;
}

}  // namespace r2r::daemon
