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

#include "state_store.hpp"

namespace r2r::daemon {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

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

struct Line {
  std::int64_t k = 0;
  json record;
  std::uint64_t end_offset = 0;  // byte offset just after the line's newline
};

// The valid lines of a segment, in order; stops at the first line that is torn or out of sequence.
std::vector<Line> read_segment(const fs::path& p, std::int64_t first_k, std::string* stopped) {
  std::vector<Line> lines;
  std::ifstream in(p, std::ios::binary);
  std::string text;
  std::uint64_t offset = 0;
  std::int64_t expect = first_k;
  while (std::getline(in, text)) {
    const bool complete = !in.eof();  // getline at EOF without '\n': a torn last line
    offset += text.size() + 1;
    if (!complete) {
      *stopped = "a torn last line";
      break;
    }
    json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("k") || !j["k"].is_number_integer()) {
      *stopped = "an unreadable line after operation " + std::to_string(expect - 1);
      break;
    }
    const std::int64_t k = j["k"].get<std::int64_t>();
    if (k != expect) {
      *stopped = "operation " + std::to_string(k) + " where " + std::to_string(expect) + " was expected";
      break;
    }
    lines.push_back({k, std::move(j), offset});
    ++expect;
  }
  return lines;
}

// A segment line by line: the records that parse, with a k that follows the previous one's (a gap is allowed,
// going back is not), and the complete lines that do not (unreadable, foreign, or out of order). A last line
// without its newline is a torn append, not an unreadable line.
struct Scan {
  std::vector<Line> good;
  int bad = 0;
  int first_bad_line = 0;         // 1-based line number in the file
  std::int64_t bad_after = 0;     // the last good operation before the first bad line
  bool torn_tail = false;
};

Scan scan_segment(const fs::path& p, std::int64_t first_k) {
  Scan s;
  std::ifstream in(p, std::ios::binary);
  std::string text;
  std::uint64_t offset = 0;
  std::int64_t last = first_k - 1;
  int number = 0;
  while (std::getline(in, text)) {
    ++number;
    offset += text.size() + 1;
    if (in.eof()) {
      s.torn_tail = true;
      break;
    }
    json j = json::parse(text, nullptr, false);
    const bool readable = !j.is_discarded() && j.is_object() && j.contains("k") && j["k"].is_number_integer();
    const std::int64_t k = readable ? j["k"].get<std::int64_t>() : 0;
    if (!readable || k <= last) {
      if (s.bad++ == 0) s.first_bad_line = number, s.bad_after = last;
      continue;
    }
    s.good.push_back({k, std::move(j), offset});
    last = k;
  }
  return s;
}

}  // namespace

bool HistoryStore::quarantine(const std::string& name, std::int64_t first_k, std::vector<std::string>* notes,
                              std::string* why) {
  const fs::path p = fs::path(dir_) / name;
  const Scan scan = scan_segment(p, first_k);
  if (scan.bad == 0) return true;
  // The file is kept as it was, beside the history, for a person to look at; the history itself keeps every
  // readable record, in segments that are each contiguous (one per run of consecutive operations).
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
  struct Run {
    std::int64_t first = 0, next = 0;
    std::string text;
  };
  std::vector<Run> runs;
  for (const Line& l : scan.good) {
    if (runs.empty() || l.k != runs.back().next) runs.push_back({l.k, l.k, ""});
    runs.back().text += l.record.dump() + "\n";
    runs.back().next = l.k + 1;
  }
  bool kept_name = false;
  for (const Run& r : runs) {
    if (r.first == first_k) kept_name = true;
    if (!write_file_atomically(dir_, segment_name(r.first), r.text, fsync_, why)) return false;
  }
  if (!kept_name) {
    fs::remove(p, ec);
    if (fsync_ && !sync_directory(dir_, why)) return false;
  }
  notes->push_back("history: " + name + " had " + std::to_string(scan.bad) + " unreadable line" +
                   (scan.bad == 1 ? "" : "s") + " (the first is line " + std::to_string(scan.first_bad_line) +
                   ", after operation " + std::to_string(scan.bad_after) + "); the file as it was is kept as " +
                   aside.string() + ", and its " + std::to_string(scan.good.size()) + " readable records stay in the history" +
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

bool HistoryStore::open(std::int64_t committed, int memory, std::deque<json>* recent,
                        std::vector<std::string>* notes, std::string* why) {
  std::error_code ec;
  if (fs::create_directories(dir_, ec))
    fs::permissions(dir_, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec, ec);
  if (ec) return *why = "cannot create " + dir_ + ": " + ec.message(), false;

  // Only a torn last line is what a crash leaves; an unreadable line anywhere else is damage, and cutting the
  // file there would delete every committed record after it: such a file is quarantined instead.
  for (const std::string& name : segments()) {
    std::int64_t first = 0;
    is_segment(name, &first);
    if (!quarantine(name, first, notes, why)) return false;
  }
  // Segments that start after the committed count hold only uncommitted operations.
  std::vector<std::string> names = segments();
  while (!names.empty()) {
    std::int64_t first = 0;
    is_segment(names.back(), &first);
    if (first <= committed) break;
    fs::remove(fs::path(dir_) / names.back(), ec);
    notes->push_back("history: removed " + names.back() + " (operations after the committed " +
                     std::to_string(committed) + ")");
    names.pop_back();
  }


  last_ = 0;
  lines_in_segment_ = 0;
  std::vector<std::vector<Line>> loaded;  // newest segment first
  for (auto it = names.rbegin(); it != names.rend(); ++it) {
    std::int64_t first = 0;
    is_segment(*it, &first);
    std::string stopped;
    const fs::path p = fs::path(dir_) / *it;
    std::vector<Line> lines = read_segment(p, first, &stopped);
    const bool newest = it == names.rbegin();
    if (newest) {
      // Cut what the state does not commit (one line at most after a crash) and any torn tail.
      std::size_t keep = lines.size();
      while (keep > 0 && lines[keep - 1].k > committed) --keep;
      const std::uint64_t size = keep == 0 ? 0 : lines[keep - 1].end_offset;
      const auto actual = fs::file_size(p, ec);
      if (!ec && actual != size) {
        if (::truncate(p.c_str(), static_cast<off_t>(size)) != 0)
          return *why = "cannot truncate " + p.string() + ": " + std::strerror(errno), false;
        notes->push_back("history: cut " + std::to_string(actual - size) + " bytes of uncommitted or torn records at the end of " +
                         it->c_str() + (stopped.empty() ? "" : " (" + stopped + ")"));
      }
      lines.resize(keep);
      last_ = lines.empty() ? first - 1 : lines.back().k;
      lines_in_segment_ = static_cast<int>(lines.size());
    } else if (!stopped.empty()) {
      notes->push_back("history: " + *it + " ends early: " + stopped);
    }
    std::size_t have = 0;
    for (const auto& l : loaded) have += l.size();
    if (static_cast<int>(have) < memory) loaded.push_back(std::move(lines));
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
    std::int64_t first = 0;
    is_segment(names.back(), &first);
    // A gap (records lost from the segment) starts a new segment so that every file stays contiguous.
    if (first + lines_in_segment_ - 1 == committed) {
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
  rotate();
  return true;
}

void HistoryStore::rotate() {
  std::vector<std::string> names = segments();
  std::error_code ec;
  while (static_cast<int>(names.size()) > keep_segments_) {
    fs::remove(fs::path(dir_) / names.front(), ec);
    names.erase(names.begin());
  }
}

bool HistoryStore::append(std::int64_t k, const json& record, std::string* why) {
  if (k != last_ + 1) return *why = "history: operation " + std::to_string(k) + " after " + std::to_string(last_), false;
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
  const std::string line = record.dump() + "\n";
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
    std::int64_t seg_first = 0;
    is_segment(name, &seg_first);
    if (seg_first > last) break;
    std::string stopped;
    for (auto& l : read_segment(fs::path(dir_) / name, seg_first, &stopped))
      if (l.k >= first && l.k <= last) out->push_back(std::move(l.record));
  }
  (void)why;
  return true;
}

}  // namespace r2r::daemon
