// kill -9 of r2rd at random moments over many cycles, restarted each time, with one fake driver running
// throughout (it reconnects and replays what was not acknowledged): the state is never refused as corrupt,
// the history is continuous, no operation is lost or counted twice — and the strategy continues exactly where
// it stopped: every operation equals the one of an uninterrupted run.
#include <algorithm>
#include <random>

#include "daemon_test_support.hpp"
#include "state_check.hpp"

using namespace r2r::daemon_test;

namespace {

constexpr int kOperations = 160;
#if defined(__has_feature)
constexpr bool kSanitized = __has_feature(address_sanitizer) || __has_feature(thread_sanitizer);
#elif defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// Operations whose record line is complete in the history files (a torn last line does not count). Cheap enough
// to poll: the kill loop below waits on this count, so that what a life does is counted in operations, not in
// milliseconds, and the test means the same on a slow disk and a fast one.
std::int64_t durable_operations(const fs::path& state_dir) {
  std::int64_t n = 0;
  std::error_code ec;
  if (!fs::exists(state_dir / "history", ec)) return 0;
  for (const auto& e : fs::directory_iterator(state_dir / "history", ec))
    if (e.path().extension() == ".jsonl") {
      const std::string text = read_text(e.path());
      n += static_cast<std::int64_t>(std::count(text.begin(), text.end(), '\n'));
    }
  return n;
}

std::vector<json> uninterrupted(const std::string& config) {
  TempDir d;
  Daemon daemon{d, config};
  daemon.start({"--plant", "socket"});
  EXPECT_TRUE(daemon.ready());
  const Finished drv = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", config,
                       "--operations", std::to_string(kOperations)},
                      d.path(), 60);
  EXPECT_EQ(drv.code, 0) << drv.err;
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0);
  return history_on_disk(daemon.state());
}

}  // namespace

TEST(Crash, KillNineAtRandomMomentsLosesAndDuplicatesNothing) {
  // On a real file system with fsync on: the kills test the write order (history, then the state's rename) of
  // the real configuration, and the syncs widen the window between a capture and its ack that kills must hit.
  TempDir d(true);
  const std::string config = config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", {kPatient});
  const std::vector<json> reference = uninterrupted(config);
  ASSERT_EQ(reference.size(), static_cast<std::size_t>(kOperations));

  Daemon daemon{d, config};
  Process driver;
  // Slow enough (period) that the kills land at every stage of an operation, not only between them.
  driver.start({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", config, "--operations",
                std::to_string(kOperations), "--period", "0.004", "--reconnect-delay", "0.01", "--give-up", "30"},
               d / "driver.out", d / "driver.err");
  // Each life is killed after a random number of further durable operations, 0..kMaxPerLife (0: during
  // start-up, or before the first operation of the life), then a random fraction of an operation period later,
  // so that the kills land at every stage of an operation (capture, record, state rename, ack). At most
  // kKills × (kMaxPerLife + 2) operations pass before the last kill (one more may land while the poll sleeps,
  // one during the offset), fewer than kOperations, so the driver is still running for all of them, on any
  // machine.
  constexpr int kKills = 20, kMaxPerLife = 4;
  static_assert(kKills * (kMaxPerLife + 2) < kOperations);
  std::mt19937 random(20240517);
  std::uniform_int_distribution<int> per_life(0, kMaxPerLife);
  std::uniform_int_distribution<int> offset_us(0, 4000);  // within one period of the driver
  int kills = 0;
  std::int64_t last_seen = 0;
  for (; kills < kKills && driver.alive(); ++kills) {
    const std::int64_t durable_before = durable_operations(daemon.state());
    const int target = per_life(random);
    daemon.start({"--plant", "socket"});
    // Under a sanitizer r2rd takes seconds to start: there the life starts counting once it answers (startup
    // kills are the plain build's part).
    if (kSanitized) {
      ASSERT_TRUE(daemon.ready()) << daemon.process.err();
    }
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (durable_operations(daemon.state()) < durable_before + target && driver.alive()) {
      ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "life " << kills + 1 << " made no progress";
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(offset_us(random)));
    daemon.process.signal(SIGKILL);
    ASSERT_EQ(daemon.process.wait(10), 128 + SIGKILL);
    // Whatever instant the kill hit, the state file is whole: the old one or the new one (absent only when
    // the first life died before its first save).
    if (fs::exists(daemon.state() / "state")) {
      std::int64_t committed = -1;
      EXPECT_TRUE(state_decodes(daemon.state(), &committed)) << "after kill " << kills + 1;
    }
    // Between lives the history may hold one uncommitted line, or a torn one, which history_on_disk cannot
    // parse; the next start cuts it (checked below).
    std::vector<json> h;
    try {
      h = history_on_disk(daemon.state());
    } catch (const json::exception&) {
    }
    if (!h.empty()) last_seen = h.back()["k"].get<std::int64_t>();
  }
  // The last life runs to the end (the driver may have finished in the previous one).
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  ASSERT_EQ(driver.wait(60), 0) << driver.err() << daemon.process.err();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::string log = daemon.process.err();
  EXPECT_EQ(log.find("refusing to start"), std::string::npos) << log;
  EXPECT_EQ(kills, kKills) << "the driver finished before every kill landed";
  EXPECT_GT(last_seen, 0) << "no kill came after the first durable operation";

  const auto h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), static_cast<std::size_t>(kOperations)) << log;
  EXPECT_TRUE(contiguous(h));
  for (std::size_t k = 0; k < h.size(); ++k) {
    EXPECT_EQ(h[k]["theta"], reference[k]["theta"]) << "operation " << k + 1 << " differs from the uninterrupted run";
    EXPECT_EQ(h[k]["J"], reference[k]["J"]) << "operation " << k + 1;
    EXPECT_TRUE(h[k]["told"].get<bool>()) << h[k].dump();
  }
  // Some operations were replayed by the driver after a restart: the mechanism was exercised.
  int replayed = 0;
  for (const auto& r : h) replayed += r["replayed"].get<bool>() ? 1 : 0;
  std::printf("[ info ] %d kills, %d operations replayed from the driver after a restart\n", kills, replayed);
}
