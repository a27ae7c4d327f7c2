// The state directory becomes full or read-only while r2rd runs, with the simulated plant and with a driver:
// r2rd reports it (log, status.persistence, a `persistence` event), keeps running on the last saved state,
// acknowledges nothing it could not save (the simulator waits, the driver keeps its captures), never leaves a
// partial file, and once the disk takes writes again saves everything waiting: the history stays contiguous,
// no operation lost or counted twice.
//
// The state directory is a small tmpfs mounted for each test. This executable first enters a private mount
// namespace (main below) so that no mount can leak into the machine's; it needs root (CI runs the tests as
// root) and skips with the reason otherwise.
#include <sched.h>
#include <sys/mount.h>

#include <cerrno>
#include <cstdio>

#include "daemon_test_support.hpp"
#include "state_check.hpp"

using namespace r2r::daemon_test;

namespace {

std::string g_no_mounts;  // why this process cannot mount ("" when it can)

enum class Plant { sim, socket };
enum class Fault { full, read_only };

struct Case {
  const char* name;
  Plant plant;
  Fault fault;
};

// ctest names the cases by this, not by the struct's bytes.
[[maybe_unused]] void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

std::string strerror_text(int e) { return std::strerror(e); }

// Fills the file system of `dir` with one file until a write fails with ENOSPC.
bool fill(const fs::path& file) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) return false;
  std::vector<char> block(64 * 1024, 'x');
  for (;;) {
    const ssize_t n = ::write(fd, block.data(), block.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
  }
  const bool full = errno == ENOSPC;
  ::close(fd);
  return full;
}

class DiskFault : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to mount a small tmpfs as the state directory";
    if (!g_no_mounts.empty()) GTEST_SKIP() << "cannot use a private mount namespace: " << g_no_mounts;
    fs::create_directories(state_);
    if (::mount("r2rd-test", state_.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=4m,mode=0700") != 0)
      GTEST_SKIP() << "mount tmpfs on " << state_ << ": " << strerror_text(errno);
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_) ::umount2(state_.c_str(), MNT_DETACH);
  }

  // Breaks the state directory the way GetParam() says; undone by repair().
  void inject() {
    if (GetParam().fault == Fault::full) {
      ASSERT_TRUE(fill(state_ / "filler")) << "could not fill the tmpfs";
    } else {
      // A save in progress holds a file open for writing for a moment: the remount waits for it.
      int err = 0;
      ASSERT_TRUE(wait_until(
          [&] {
            if (::mount(nullptr, state_.c_str(), nullptr, MS_REMOUNT | MS_RDONLY, nullptr) == 0) return true;
            err = errno;
            return false;
          },
          10))
          << "remount read-only: " << strerror_text(err);
    }
  }
  void repair() {
    if (GetParam().fault == Fault::full)
      fs::remove(state_ / "filler");
    else
      ASSERT_EQ(::mount(nullptr, state_.c_str(), nullptr, MS_REMOUNT, nullptr), 0) << strerror_text(errno);
  }
  const char* expected_error() const {
    return GetParam().fault == Fault::full ? "No space left on device" : "Read-only file system";
  }

  TempDir dir_;
  fs::path state_ = dir_ / "state";
  bool mounted_ = false;
};

std::string quick_config(TempDir& d) {
  return config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", {{"fsync: true ", "fsync: false"}});
}

std::int64_t durable(Control& c) { return c.result("status")["operations"]["durable"].get<std::int64_t>(); }

// The history holds whole lines only (history_on_disk parses each), operations 1..n, n = the state file's
// (one more while a save is refused: a line whose state save failed, uncommitted, cut at the next start).
void expect_consistent(const fs::path& state_dir, std::int64_t* saved, bool running = false) {
  std::int64_t ops = -1;
  ASSERT_TRUE(state_decodes(state_dir, &ops));
  const auto h = history_on_disk(state_dir);
  if (running) {
    EXPECT_TRUE(static_cast<std::int64_t>(h.size()) == ops || static_cast<std::int64_t>(h.size()) == ops + 1)
        << h.size() << " history lines, the state commits " << ops;
  } else {
    EXPECT_EQ(static_cast<std::int64_t>(h.size()), ops);
  }
  EXPECT_TRUE(contiguous(h));
  EXPECT_FALSE(fs::exists(state_dir / ".state.tmp")) << "a partial state file was left behind";
  *saved = ops;
}

}  // namespace

TEST_P(DiskFault, ReportedNothingAckedUnsavedAndAllSavedOnceTheDiskIsBack) {
  const Case& k = GetParam();
  Daemon daemon{dir_, quick_config(dir_)};
  constexpr int kDriverOperations = 80;
  Process driver;
  if (k.plant == Plant::sim) {
    daemon.start({"--rate", "50"});
  } else {
    daemon.start({"--plant", "socket"});
    driver.start({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", daemon.config,
                  "--operations", std::to_string(kDriverOperations), "--period", "0.02", "--give-up", "30"},
                 dir_ / "driver.out", dir_ / "driver.err");
  }
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control events, c;
  ASSERT_TRUE(events.connect(daemon.control()));
  ASSERT_TRUE(events.result("subscribe", {{"events", {"persistence"}}}).is_object());
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(wait_until([&] { return durable(c) >= 5; }, 20)) << daemon.process.err();

  inject();
  if (HasFatalFailure()) return;
  json st;
  ASSERT_TRUE(wait_until(
      [&] {
        st = c.result("status");
        return !st["persistence"]["ok"].get<bool>();
      },
      10))
      << daemon.process.err();
  EXPECT_NE(st["persistence"]["error"].get<std::string>().find(expected_error()), std::string::npos)
      << st["persistence"].dump();
  EXPECT_TRUE(st["persistence"]["since"].is_number());
  // Nothing more is acknowledged while the disk refuses: the count holds still, the outputs wait.
  const std::int64_t held = st["operations"]["durable"].get<std::int64_t>();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  st = c.result("status");
  EXPECT_EQ(st["operations"]["durable"].get<std::int64_t>(), held);
  EXPECT_GE(st["persistence"]["pending"].get<int>(), 1) << st["persistence"].dump();
  // The daemon is up but not saving, and says so in its state, not only in the persistence object.
  EXPECT_EQ(st["state"], "not_saving");
  EXPECT_TRUE(daemon.process.alive());
  EXPECT_NE(daemon.process.err().find(expected_error()), std::string::npos) << daemon.process.err();
  std::int64_t saved = 0;
  expect_consistent(state_, &saved, true);
  EXPECT_EQ(saved, held) << "the state file is the last good one";

  repair();
  if (HasFatalFailure()) return;
  ASSERT_TRUE(wait_until([&] { return c.result("status")["persistence"]["ok"].get<bool>(); }, 10))
      << daemon.process.err();
  ASSERT_TRUE(wait_until([&] { return durable(c) >= held + 5; }, 20)) << daemon.process.err();
  EXPECT_EQ(c.result("status")["state"], "running");
  // The subscriber heard of both: the refusal (with the reason) and the recovery.
  std::vector<json> heard;
  std::string line;
  while (events.line(&line, 0.3)) {
    const json e = json::parse(line, nullptr, false);
    if (e.is_object() && e.value("event", "") == "persistence") heard.push_back(e["data"]);
  }
  ASSERT_GE(heard.size(), 2u);
  EXPECT_FALSE(heard.front()["ok"].get<bool>());
  EXPECT_NE(heard.front()["error"].get<std::string>().find(expected_error()), std::string::npos);
  EXPECT_TRUE(heard.back()["ok"].get<bool>());

  if (k.plant == Plant::socket) {
    ASSERT_EQ(driver.wait(30), 0) << driver.err();
  }
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  expect_consistent(state_, &saved);
  if (k.plant == Plant::socket) {
    EXPECT_EQ(saved, kDriverOperations);
    // Every operation told once: none was lost and played again as new, none stored twice.
    for (const auto& r : history_on_disk(state_)) EXPECT_TRUE(r["told"].get<bool>() || r["kind"] == "late") << r.dump();
  }
}

INSTANTIATE_TEST_SUITE_P(Disk, DiskFault,
                         ::testing::Values(Case{"sim_full", Plant::sim, Fault::full},
                                           Case{"sim_read_only", Plant::sim, Fault::read_only},
                                           Case{"socket_full", Plant::socket, Fault::full},
                                           Case{"socket_read_only", Plant::socket, Fault::read_only}),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

// Stopped while the disk is full, r2rd says how much it could not save and exits 1; the state file is the last
// good one, and the driver, which kept those captures, replays them to the next r2rd: none is lost.
class DiskFaultStop : public DiskFault {};

TEST_P(DiskFaultStop, SigtermWhileFullLosesNothingTheDriverKept) {
  Daemon daemon{dir_, quick_config(dir_)};
  constexpr int kOperations = 40;
  daemon.start({"--plant", "socket"});
  Process driver;
  driver.start({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", daemon.config,
                "--operations", std::to_string(kOperations), "--period", "0.02", "--reconnect-delay", "0.05",
                "--give-up", "30"},
               dir_ / "driver.out", dir_ / "driver.err");
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(wait_until([&] { return durable(c) >= 5; }, 20)) << daemon.process.err();
  inject();
  if (HasFatalFailure()) return;
  ASSERT_TRUE(wait_until([&] { return c.result("status")["persistence"]["pending"].get<int>() >= 1; }, 10))
      << daemon.process.err();
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(20), 1) << daemon.process.err();
  EXPECT_NE(daemon.process.err().find("could not be saved"), std::string::npos) << daemon.process.err();
  std::int64_t saved = 0;
  expect_consistent(state_, &saved, true);
  EXPECT_GE(saved, 5);

  repair();
  if (HasFatalFailure()) return;
  daemon.start({"--plant", "socket"});
  ASSERT_EQ(driver.wait(30), 0) << driver.err() << daemon.process.err();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  expect_consistent(state_, &saved);
  EXPECT_EQ(saved, kOperations);
  EXPECT_EQ(driver.err().find(" 0 replayed"), std::string::npos) << driver.err();
}

INSTANTIATE_TEST_SUITE_P(Disk, DiskFaultStop,
                         ::testing::Values(Case{"socket_full", Plant::socket, Fault::full},
                                           Case{"socket_read_only", Plant::socket, Fault::read_only}),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

// Started on a disk that is already full or read-only (a restart by systemd after the disk filled up), r2rd
// used to exit 1 at its first state save, and Restart=on-failure started it again and again. It starts, says
// it is not saving, and saves once the disk takes writes again.
class DiskFaultAtStart : public DiskFault {};

TEST_P(DiskFaultAtStart, StartsNotSavingAndSavesOnceTheDiskIsBack) {
  Daemon daemon{dir_, quick_config(dir_)};
  ASSERT_EQ(run(daemon.argv({"--trigger", "continuous", "--operations", "5"}), dir_.path(), 60).code, 0);
  inject();
  if (HasFatalFailure()) return;
  daemon.start({"--rate", "50"});
  Control c;
  ASSERT_TRUE(c.connect(daemon.control())) << daemon.process.err();
  json st;
  ASSERT_TRUE(wait_until(
      [&] {
        st = c.result("status");
        return st["persistence"].is_object() && !st["persistence"]["ok"].get<bool>();
      },
      10))
      << st.dump() << daemon.process.err();
  EXPECT_EQ(st["state"], "not_saving");
  EXPECT_NE(st["persistence"]["error"].get<std::string>().find(expected_error()), std::string::npos)
      << st["persistence"].dump();
  EXPECT_EQ(st["operations"]["durable"], 5);
  repair();
  if (HasFatalFailure()) return;
  ASSERT_TRUE(wait_until([&] { return durable(c) >= 10; }, 20)) << daemon.process.err();
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  std::int64_t saved = 0;
  expect_consistent(state_, &saved);
  EXPECT_GE(saved, 10);
}

INSTANTIATE_TEST_SUITE_P(Disk, DiskFaultAtStart,
                         ::testing::Values(Case{"sim_full", Plant::sim, Fault::full},
                                           Case{"sim_read_only", Plant::sim, Fault::read_only}),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  // Before any thread exists (unshare(CLONE_NEWNS) needs an unshared fs_struct): a private copy of the mount
  // table, so that the test's tmpfs mounts and remounts are invisible outside and vanish with the process.
  if (::geteuid() == 0) {
    if (::unshare(CLONE_NEWNS) != 0)
      g_no_mounts = "unshare(CLONE_NEWNS): " + strerror_text(errno);
    else if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0)
      g_no_mounts = "mount --make-rprivate /: " + strerror_text(errno);
  }
  return RUN_ALL_TESTS();
}
