// The history files (daemon/src/history_store.hpp): append, rotation, and the reconciliation after a crash
// (an uncommitted last line, a torn line) that keeps the history ending at the committed operation.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <deque>

#include "daemon_test_support.hpp"
#include "history_store.hpp"

using namespace r2r::daemon;
using r2r::daemon_test::TempDir;
using nlohmann::json;

namespace {

json rec(std::int64_t k) { return {{"k", k}, {"J", 1.0 / static_cast<double>(k)}}; }

void fill(HistoryStore& h, std::int64_t from, std::int64_t to) {
  std::string why;
  for (std::int64_t k = from; k <= to; ++k) ASSERT_TRUE(h.append(k, rec(k), &why)) << why;
}

}  // namespace

TEST(HistoryStore, RotatesAndKeepsTheNewestSegments) {
  TempDir d;
  HistoryStore h((d / "history").string(), 10, 3, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(0, 100, &recent, &notes, &why)) << why;
  fill(h, 1, 45);
  const auto segs = h.segments();
  ASSERT_EQ(segs.size(), 3u);  // 5 written, the 2 oldest deleted
  EXPECT_EQ(segs.front(), "000000000021.jsonl");
  EXPECT_EQ(segs.back(), "000000000041.jsonl");
  std::string bad;
  EXPECT_FALSE(h.append(47, rec(47), &bad));  // a gap is refused
  HistoryStore again((d / "history").string(), 10, 3, false);
  ASSERT_TRUE(again.open(45, 12, &recent, &notes, &why)) << why;
  ASSERT_EQ(recent.size(), 12u);
  EXPECT_EQ(recent.front()["k"], 34);
  EXPECT_EQ(recent.back()["k"], 45);
  EXPECT_TRUE(notes.empty());
  fill(again, 46, 47);
}

TEST(HistoryStore, CutsUncommittedAndTornRecordsAfterACrash) {
  TempDir d;
  {
    HistoryStore h((d / "history").string(), 100, 3, false);
    std::deque<json> recent;
    std::vector<std::string> notes;
    std::string why;
    ASSERT_TRUE(h.open(0, 100, &recent, &notes, &why));
    fill(h, 1, 20);
  }
  // A torn line after 20 (power cut during append), and the state committed only 19.
  {
    std::ofstream f(d / "history" / "000000000001.jsonl", std::ios::app);
    f << "{\"k\": 21, \"J\": 0.0";
  }
  HistoryStore h((d / "history").string(), 100, 3, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(19, 100, &recent, &notes, &why)) << why;
  ASSERT_EQ(recent.size(), 19u);
  EXPECT_EQ(recent.back()["k"], 19);
  ASSERT_FALSE(notes.empty());
  EXPECT_NE(notes[0].find("cut"), std::string::npos) << notes[0];
  fill(h, 20, 22);
  const auto all = r2r::daemon_test::history_on_disk(d.path());
  EXPECT_EQ(all.size(), 22u);
  EXPECT_TRUE(r2r::daemon_test::contiguous(all));
}

TEST(HistoryStore, UnreadableLinesInTheMiddleAreQuarantinedAndTheRecordsAfterThemKept) {
  // Two damaged lines (records 5 and 12) in the newest segment, and a torn last line as a crash leaves: the
  // torn line is cut, the damaged ones are removed, every readable record stays, in contiguous segments.
  TempDir d;
  {
    HistoryStore h((d / "history").string(), 100, 10, false);
    std::deque<json> recent;
    std::vector<std::string> notes;
    std::string why;
    ASSERT_TRUE(h.open(0, 100, &recent, &notes, &why));
    fill(h, 1, 20);
  }
  const auto segment = d / "history" / "000000000001.jsonl";
  std::string text = r2r::daemon_test::read_text(segment);
  auto line_start = [&text](int k) {
    std::size_t at = 0;
    for (int j = 1; j < k; ++j) at = text.find('\n', at) + 1;
    return at;
  };
  text.replace(line_start(12), 1, "\x01");  // not JSON any more
  text.replace(line_start(5), text.find('\n', line_start(5)) - line_start(5), "{\"k\": 3}");  // goes back
  text += "{\"k\": 21, \"J\"";
  r2r::daemon_test::write_text(segment, text);

  HistoryStore h((d / "history").string(), 100, 10, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(20, 100, &recent, &notes, &why)) << why;
  ASSERT_EQ(recent.size(), 18u);
  std::vector<std::int64_t> ks;
  for (const auto& r : recent) ks.push_back(r["k"].get<std::int64_t>());
  EXPECT_EQ(ks, (std::vector<std::int64_t>{1, 2, 3, 4, 6, 7, 8, 9, 10, 11, 13, 14, 15, 16, 17, 18, 19, 20}));
  EXPECT_EQ(h.segments(), (std::vector<std::string>{"000000000001.jsonl", "000000000006.jsonl", "000000000013.jsonl"}));
  std::string all;
  for (const auto& n : notes) all += n + "\n";
  EXPECT_NE(all.find("2 unreadable lines (the first is line 5, after operation 4)"), std::string::npos) << all;
  EXPECT_NE(all.find("quarantine"), std::string::npos) << all;
  std::vector<std::filesystem::path> aside;
  for (const auto& e : std::filesystem::directory_iterator(d / "history" / "quarantine")) aside.push_back(e.path());
  ASSERT_EQ(aside.size(), 1u);
  EXPECT_EQ(r2r::daemon_test::read_text(aside[0]), text) << "the file is kept as it was";
  // Appends continue in the newest segment, and every segment is readable through read_range.
  fill(h, 21, 22);
  std::vector<json> range;
  ASSERT_TRUE(h.read_range(1, 22, &range, &why));
  EXPECT_EQ(range.size(), 20u);
  EXPECT_EQ(range.back()["k"], 22);
}

TEST(HistoryStore, AFailedAppendLeavesNoPartialLineAndTheSameOperationCanBeRetried) {
  // RLIMIT_FSIZE stands for a full disk without root: the write stops part-way through the line (a short
  // write, then EFBIG), as on a file system that runs out of space mid-line.
  TempDir d;
  HistoryStore h((d / "history").string(), 100, 3, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(0, 10, &recent, &notes, &why)) << why;
  fill(h, 1, 3);
  const auto segment = d / "history" / h.segments().back();
  const auto good = std::filesystem::file_size(segment);
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto previous = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = good + 5;  // room for 5 bytes of the next line
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const bool appended = h.append(4, rec(4), &why);
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, previous);
  ASSERT_FALSE(appended);
  EXPECT_NE(why.find("File too large"), std::string::npos) << why;
  EXPECT_EQ(std::filesystem::file_size(segment), good) << "the partial line was not cut back";
  EXPECT_EQ(h.last(), 3);
  ASSERT_TRUE(h.append(4, rec(4), &why)) << why;
  std::vector<json> all;
  ASSERT_TRUE(h.read_range(1, 10, &all, &why));
  ASSERT_EQ(all.size(), 4u);
  for (std::size_t k = 0; k < all.size(); ++k) EXPECT_EQ(all[k]["k"], static_cast<int>(k) + 1);
}
