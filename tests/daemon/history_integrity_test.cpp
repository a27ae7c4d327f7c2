// The history's integrity (daemon/src/history_store.hpp): records carry a checksum, so a relabelled record is
// told from an intact one; quarantine keeps every intact record; a missing segment is reported; a history
// ahead of the state is refused, never cut; the state directory's lock notices a re-created directory.
#include <gtest/gtest.h>

#include <deque>

#include "daemon_test_support.hpp"
#include "history_store.hpp"
#include "state_store.hpp"

using namespace r2r::daemon;
using r2r::daemon_test::read_text;
using r2r::daemon_test::TempDir;
using r2r::daemon_test::write_text;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json rec(std::int64_t k) { return {{"k", k}, {"J", 1.0 / static_cast<double>(k)}, {"kind", "planned"}}; }

void fill(HistoryStore& h, std::int64_t from, std::int64_t to) {
  std::string why;
  for (std::int64_t k = from; k <= to; ++k) ASSERT_TRUE(h.append(k, rec(k), &why)) << why;
}

// A fresh history of operations 1..n.
void make_history(const fs::path& dir, std::int64_t n, int segment_operations = 100) {
  HistoryStore h(dir.string(), segment_operations, 100, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(0, 10, &recent, &notes, &why)) << why;
  fill(h, 1, n);
}

std::string joined(const std::vector<std::string>& notes) {
  std::string all;
  for (const auto& n : notes) all += n + "\n";
  return all;
}

std::map<std::string, std::string> files_of(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[e.path().lexically_relative(dir).string()] = read_text(e.path());
  return out;
}

}  // namespace

TEST(HistoryLine, CarriesAChecksumThatEveryChangedByteBreaks) {
  const json r = rec(25);
  const std::string line = encode_history_line(r);
  ASSERT_EQ(line.back(), '\n');
  const std::string body = line.substr(0, line.size() - 1);
  EXPECT_TRUE(json::parse(body).contains("crc")) << "still one JSON object per line: " << body;
  json back;
  std::string why;
  ASSERT_TRUE(decode_history_line(body, &back, &why)) << why;
  EXPECT_EQ(back, r) << "the checksum is removed on reading";
  // Any single changed byte is refused (the id, the values, the checksum and its member name).
  for (std::size_t at = 0; at < body.size(); ++at) {
    std::string damaged = body;
    damaged[at] = damaged[at] == '5' ? '3' : '5';
    json out;
    EXPECT_FALSE(decode_history_line(damaged, &out, &why)) << damaged;
  }
  // A line of r2rd before checksums reads as it is; one whose checksum was moved does not.
  EXPECT_TRUE(decode_history_line(R"({"k":3,"J":0.5})", &back, &why));
  EXPECT_EQ(back["k"], 3);
  EXPECT_FALSE(decode_history_line(R"({"crc":"00000000","k":3})", &back, &why));
}

TEST(HistoryIntegrity, ARelabelledRecordIsQuarantinedAndTheIntactOnesAfterItStay) {
  // Record 25 relabelled 35: it used to be kept as 35 (in a new segment), and the intact 26..30 left the live
  // history as "out of order", so that k = 35 appeared twice once operations went on.
  TempDir d;
  const fs::path dir = d / "history";
  make_history(dir, 30);
  const fs::path segment = dir / "000000000001.jsonl";
  std::string text = read_text(segment);
  const auto at = text.find("\"k\":25");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 6, "\"k\":35");
  write_text(segment, text);

  HistoryStore h(dir.string(), 100, 100, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(30, 100, &recent, &notes, &why)) << why;
  std::vector<std::int64_t> ks;
  for (const auto& r : recent) ks.push_back(r["k"].get<std::int64_t>());
  std::vector<std::int64_t> expected;
  for (std::int64_t k = 1; k <= 30; ++k)
    if (k != 25) expected.push_back(k);
  EXPECT_EQ(ks, expected);
  const std::string all = joined(notes);
  EXPECT_NE(all.find("checksum mismatch"), std::string::npos) << all;
  EXPECT_NE(all.find("operations 25..25 are missing"), std::string::npos) << all;
  fill(h, 31, 36);
  std::vector<json> range;
  ASSERT_TRUE(h.read_range(1, 100, &range, &why));
  std::map<std::int64_t, int> seen;
  for (const auto& r : range) ++seen[r["k"].get<std::int64_t>()];
  for (const auto& [k, n] : seen) EXPECT_EQ(n, 1) << "operation " << k << " is in the history " << n << " times";
  EXPECT_EQ(range.size(), 35u);
  // The damaged file is kept aside as it was.
  ASSERT_TRUE(fs::exists(dir / "quarantine"));
  EXPECT_EQ(read_text(fs::directory_iterator(dir / "quarantine")->path()), text);
}

TEST(HistoryIntegrity, AMissingMiddleSegmentIsReported) {
  TempDir d;
  const fs::path dir = d / "history";
  make_history(dir, 40, 10);
  ASSERT_TRUE(fs::remove(dir / "000000000011.jsonl"));
  HistoryStore h(dir.string(), 10, 100, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(40, 100, &recent, &notes, &why)) << why;
  const std::string all = joined(notes);
  EXPECT_NE(all.find("operations 11..20 are missing"), std::string::npos) << all;
  EXPECT_EQ(recent.size(), 30u);
}

TEST(HistoryIntegrity, AHistoryAheadOfTheStateIsRefusedAndLeftAsItIs) {
  // A lost state file (committed 0) or an older one (20): the start used to remove every record after it.
  TempDir d;
  const fs::path dir = d / "history";
  make_history(dir, 50, 10);
  const auto before = files_of(dir);
  for (std::int64_t committed : {0, 20, 48}) {
    HistoryStore h(dir.string(), 10, 100, false);
    std::int64_t stored = 0;
    std::string why;
    ASSERT_TRUE(h.stored_last(&stored, &why)) << why;
    EXPECT_EQ(stored, 50);
    std::deque<json> recent;
    std::vector<std::string> notes;
    EXPECT_FALSE(h.open(committed, 100, &recent, &notes, &why)) << committed;
    EXPECT_NE(why.find("holds operations up to 50 but the state commits " + std::to_string(committed)),
              std::string::npos)
        << why;
    EXPECT_EQ(files_of(dir), before) << "nothing changed for committed " << committed;
  }
  // One uncommitted record is what a crash between the history's sync and the state's rename leaves: cut.
  HistoryStore h(dir.string(), 10, 100, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(49, 100, &recent, &notes, &why)) << why;
  EXPECT_EQ(recent.back()["k"], 49);
}

TEST(HistoryIntegrity, RotationAfterAQuarantineSplitKeepsTheConfiguredOperations) {
  // A damaged line splits its segment in two: a retention by file count would then delete one segment more.
  TempDir d;
  const fs::path dir = d / "history";
  make_history(dir, 25, 10);  // 1..10, 11..20, 21..25
  const fs::path segment = dir / "000000000011.jsonl";
  std::string text = read_text(segment);
  text[text.find("\"k\":15") + 2] = 'x';
  write_text(segment, text);
  HistoryStore h(dir.string(), 10, 3, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(25, 100, &recent, &notes, &why)) << why;
  fill(h, 26, 31);  // starts segment 31: keeps the operations from 11 on
  std::vector<json> range;
  ASSERT_TRUE(h.read_range(1, 100, &range, &why));
  ASSERT_FALSE(range.empty());
  EXPECT_EQ(range.front()["k"], 11);
  EXPECT_EQ(range.size(), 20u);  // 11..31 without 15
}

TEST(DirectoryLock, HoldsTheDirectoryAndNoticesARecreatedPath) {
  TempDir d;
  const fs::path dir = d / "state";
  fs::create_directories(dir);
  DirectoryLock first;
  std::string why;
  ASSERT_EQ(first.acquire(dir.string(), &why), DirectoryLock::Acquire::held) << why;
  DirectoryLock second;
  EXPECT_EQ(second.acquire(dir.string(), &why), DirectoryLock::Acquire::in_use);
  EXPECT_TRUE(first.still_ours(&why)) << why;
  StateStore store(dir.string(), false);
  store.guard(&first);
  PersistedState s;
  ASSERT_TRUE(store.save(s, &why)) << why;

  // The directory moved away and the path made again: a second r2rd can lock the new one; the first's stores
  // refuse to write there.
  fs::rename(dir, d / "state.old");
  fs::create_directories(dir);
  EXPECT_EQ(second.acquire(dir.string(), &why), DirectoryLock::Acquire::held) << why;
  EXPECT_FALSE(first.still_ours(&why));
  EXPECT_NE(why.find("no longer the directory this r2rd locked"), std::string::npos) << why;
  int error = -1;
  EXPECT_FALSE(store.save(s, &why, &error));
  EXPECT_FALSE(fs::exists(dir / "state")) << "the first daemon wrote into the second one's directory";
  HistoryStore h((dir / "history").string(), 10, 3, false);
  h.guard(&first);
  std::deque<json> recent;
  std::vector<std::string> notes;
  ASSERT_TRUE(h.open(0, 10, &recent, &notes, &why)) << why;
  EXPECT_FALSE(h.append(1, rec(1), &why));
  EXPECT_TRUE(h.segments().empty());
}

TEST(HistoryIntegrity, AQuarantineInterruptedByACrashLosesNothingOnTheNextStart) {
  // The crash came after the quarantine wrote the new segment of records 11..20 and before it replaced the
  // damaged file: that file is still whole, and the new segment repeats its records.
  TempDir d;
  const fs::path dir = d / "history";
  make_history(dir, 20);
  const fs::path segment = dir / "000000000001.jsonl";
  std::string text = read_text(segment);
  text[text.find("\"k\":10") + 5] = '7';  // 10 -> 17: its checksum no longer matches
  write_text(segment, text);
  std::string piece;
  for (std::int64_t k = 11; k <= 20; ++k) piece += encode_history_line(rec(k));
  write_text(dir / "000000000011.jsonl", piece);

  HistoryStore h(dir.string(), 100, 100, false);
  std::deque<json> recent;
  std::vector<std::string> notes;
  std::string why;
  ASSERT_TRUE(h.open(20, 100, &recent, &notes, &why)) << why;
  std::vector<std::int64_t> ks;
  for (const auto& r : recent) ks.push_back(r["k"].get<std::int64_t>());
  std::vector<std::int64_t> expected{1, 2, 3, 4, 5, 6, 7, 8, 9};
  for (std::int64_t k = 11; k <= 20; ++k) expected.push_back(k);
  EXPECT_EQ(ks, expected) << joined(notes);
  EXPECT_EQ(h.segments(), (std::vector<std::string>{"000000000001.jsonl", "000000000011.jsonl"}));
}
