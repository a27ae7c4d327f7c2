// Fault injection through r2r-fake-driver: a late capture (after the capture timeout), a driver that goes
// silent after taking a profile, one that never says hello, a disconnect in the middle of a capture, NaN and
// Inf samples, short and long captures, a frame declaring a payload beyond the protocol's maximum, a corrupt
// frame, a duplicate capture, a wrong protocol version, a second driver, a storm of broken connections. Each
// time the daemon stays up, reports the error, keeps the last good state, and the operation count is
// continuous after the recovery (each operation once).
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>

#include <cmath>

#include "daemon_test_support.hpp"
#include "frame_io.hpp"
#include "state_check.hpp"

using namespace r2r::daemon_test;

namespace {

struct Fault {
  const char* name;
  std::vector<std::string> flags;
  const char* reported;  // in status.plant.last_error.message ("" : a duplicate, counted instead)
  bool replayed = false;  // operation 5's capture arrived on a later connection than the one it was served on
  int attempts = 1;       // operation 5 was served at least this often
};

// ctest names the cases by this, not by the struct's bytes.
[[maybe_unused]] void PrintTo(const Fault& f, std::ostream* os) { *os << f.name; }

class FaultInjection : public ::testing::TestWithParam<Fault> {};

std::string quick_config(TempDir& d) {
  // Short capture and idle timeouts keep the timeout cases fast (the hello timeout is the idle timeout when
  // that is shorter than 5 s); everything else is the shipped config.
  return config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml",
                     {{"capture_timeout: 1.0 ", "capture_timeout: 0.3 "},
                      {"idle_timeout: 30.0 ", "idle_timeout: 3.0  "},
                      {"fsync: true ", "fsync: false"},
                      kPatient});
}

}  // namespace

TEST_P(FaultInjection, DaemonRecoversAndCountsEachOperationOnce) {
  const Fault& f = GetParam();
  TempDir d;
  Daemon daemon{d, quick_config(d)};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  std::vector<std::string> argv{exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config",
                                daemon.config,          "--operations", "12",   "--reconnect-delay", "0.05"};
  argv.insert(argv.end(), f.flags.begin(), f.flags.end());
  const Finished drv = run(argv, d.path(), 30);
  EXPECT_EQ(drv.code, 0) << drv.err;
  EXPECT_NE(drv.err.find(std::string("injecting '") + f.name), std::string::npos) << drv.err;
  ASSERT_TRUE(daemon.process.alive()) << daemon.process.err();

  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  const json st = c.result("status");
  EXPECT_EQ(st["operations"]["durable"], 12) << st.dump(1);
  EXPECT_EQ(st["state"], "running");
  EXPECT_TRUE(st["persistence"]["ok"].get<bool>()) << st["persistence"].dump();
  EXPECT_EQ(st["plant"]["in_flight"], 0) << "nothing is in flight once the driver is done";
  std::int64_t saved = -1;
  EXPECT_TRUE(state_decodes(daemon.state(), &saved));
  EXPECT_EQ(saved, 12);
  if (std::string(f.reported).empty()) {
    EXPECT_GE(st["plant"]["duplicates"].get<int>(), 1) << st["plant"].dump();
  } else {
    EXPECT_GE(st["plant"]["errors"].get<int>(), 1) << st["plant"].dump();
    ASSERT_FALSE(st["plant"]["last_error"].is_null());
    EXPECT_NE(st["plant"]["last_error"]["message"].get<std::string>().find(f.reported), std::string::npos)
        << st["plant"]["last_error"].dump();
  }
  const json h = c.result("history", {{"n", 100}});
  std::vector<json> ops(h["operations"].begin(), h["operations"].end());
  ASSERT_EQ(ops.size(), 12u);
  EXPECT_TRUE(contiguous(ops));
  for (const auto& r : ops) EXPECT_TRUE(r["J"].is_number()) << r.dump();
  // The broken operation was played again (or replayed) and then counted once, told once.
  int told = 0;
  for (const auto& r : ops) told += r["told"].get<bool>() ? 1 : 0;
  EXPECT_EQ(told, 12);
  EXPECT_EQ(ops[4]["replayed"].get<bool>(), f.replayed) << ops[4].dump();
  EXPECT_GE(ops[4]["attempts"].get<int>(), f.attempts) << ops[4].dump();
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  EXPECT_TRUE(contiguous(history_on_disk(daemon.state())));
}

INSTANTIATE_TEST_SUITE_P(
    Faults, FaultInjection,
    // timeout: the capture comes late, after the timeout closed the connection; the driver sends it again on
    // the next one, where it is matched by id and profile, stored once and flagged replayed.
    ::testing::Values(Fault{"timeout", {"--timeout-at", "5"}, "timeout", true},
                      Fault{"silent", {"--silent-at", "5"}, "operation 5 in flight (capture timeout)", false, 2},
                      Fault{"no_hello", {"--no-hello"}, "no hello within 3.0 s"},
                      Fault{"disconnect", {"--disconnect-at", "5"}, "connection lost", true},
                      Fault{"nan", {"--nan-at", "5"}, "non-finite current", false, 2},
                      Fault{"inf", {"--inf-at", "5"}, "non-finite current", false, 2},
                      Fault{"short", {"--short-at", "5"}, "short or long capture", false, 2},
                      Fault{"long", {"--long-at", "5"}, "short or long capture", false, 2},
                      Fault{"oversized", {"--oversized-at", "5"}, "declared payload too long", true},
                      Fault{"corrupt", {"--corrupt-at", "5"}, "CRC mismatch", true},
                      Fault{"duplicate", {"--duplicate-at", "5"}, ""},
                      // A driver that gives up on operation 5 and then claims operation 6, or tags the capture of
                      // 5 with 6: never stored (6 was served to no one), operation 5 served again, nothing wedged.
                      Fault{"fault_then_next", {"--fault-then-next-at", "5"}, "is not one this daemon served", false, 2},
                      Fault{"wrong_id", {"--wrong-id-at", "5"}, "is not one this daemon served", false, 2}),
    [](const ::testing::TestParamInfo<Fault>& i) { return std::string(i.param.name); });

TEST(FaultInjectionProtocol, WrongVersionIsRefusedAndTheNextDriverContinues) {
  TempDir d;
  Daemon daemon{d, quick_config(d)};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const std::string drv = daemon.driver().string();
  const Finished first = run({exe("r2r-fake-driver"), "--socket", drv, "--config", daemon.config, "--operations", "4"},
                        d.path());
  ASSERT_EQ(first.code, 0) << first.err;
  const Finished wrong = run({exe("r2r-fake-driver"), "--socket", drv, "--config", daemon.config, "--operations", "4",
                         "--protocol-version", "99"},
                        d.path());
  EXPECT_EQ(wrong.code, 3) << wrong.err;
  EXPECT_NE(wrong.err.find("version 99"), std::string::npos) << wrong.err;
  ASSERT_TRUE(daemon.process.alive());
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  const json st = c.result("status");
  EXPECT_NE(st["plant"]["last_error"]["message"].get<std::string>().find("protocol version 99"), std::string::npos)
      << st["plant"].dump();
  const Finished next = run({exe("r2r-fake-driver"), "--socket", drv, "--config", daemon.config, "--operations", "4"},
                       d.path());
  ASSERT_EQ(next.code, 0) << next.err;
  const auto h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 8u);
  EXPECT_TRUE(contiguous(h));
}

TEST(FaultInjectionProtocol, ASecondDriverIsRefusedWhileOneIsAttached) {
  TempDir d;
  Daemon daemon{d, quick_config(d)};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  // The first driver stays attached until the test ends it, and the second one retries until the test has seen
  // it refused: no window of time decides the verdict however long either takes to start (a loaded machine, a
  // sanitizer build). The waits only bound an r2rd that never answers.
  Process slow;
  slow.start({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", daemon.config, "--period",
              "0.05"},
             d / "slow.out", d / "slow.err");
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(wait_until([&] { return c.result("status")["plant"]["connected"].get<bool>(); }, 30));
  Process second;
  second.start({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", daemon.config,
                "--operations", "1", "--give-up", "600"},
               d / "second.out", d / "second.err");
  EXPECT_TRUE(wait_until([&] { return second.err().find("another driver is attached") != std::string::npos; }, 60))
      << second.err();
  EXPECT_TRUE(second.alive()) << "a refused driver retries: " << second.err();
  ASSERT_TRUE(slow.alive()) << "the first driver left before the second was refused:\n" << slow.err();
  // The attached driver's operations went on meanwhile.
  const int before = c.result("status")["operations"]["durable"].get<int>();
  EXPECT_TRUE(wait_until([&] { return c.result("status")["operations"]["durable"].get<int>() > before + 2; }, 30));
  second.signal(SIGTERM);
  slow.signal(SIGTERM);
  EXPECT_EQ(slow.wait(20), 128 + SIGTERM) << slow.err();
  EXPECT_EQ(second.wait(20), 128 + SIGTERM) << second.err();
  EXPECT_TRUE(contiguous(history_on_disk(daemon.state())));
}

namespace {

std::size_t open_fds(pid_t pid) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd")) ++n;
  return n;
}

// One short-lived client of the driver socket: closes at once, or after half a hello, or after garbage.
void broken_client(const fs::path& socket, int variant) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, socket.c_str(), sizeof a.sun_path - 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return;
  timeval tv{1, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    // A hello header (magic 'R2RD', type 1) that announces 100 bytes of payload, followed by 10 of them.
    const std::uint8_t half_hello[22] = {0x52, 0x32, 0x52, 0x44, 1, 0, 0, 0, 100, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    std::uint8_t garbage[64];
    for (std::size_t k = 0; k < sizeof garbage; ++k) garbage[k] = static_cast<std::uint8_t>(k * 37 + variant);
    if (variant % 3 == 1) ::send(fd, half_hello, sizeof half_hello, MSG_NOSIGNAL);
    if (variant % 3 == 2) ::send(fd, garbage, sizeof garbage, MSG_NOSIGNAL);
  }
  ::close(fd);
}

}  // namespace

TEST(FaultInjectionProtocol, AReconnectStormLeavesNoTraceAndTheNextDriverCounts) {
  TempDir d;
  Daemon daemon{d, quick_config(d)};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const std::string drv = daemon.driver().string();
  const Finished first = run({exe("r2r-fake-driver"), "--socket", drv, "--config", daemon.config, "--operations", "4"},
                             d.path());
  ASSERT_EQ(first.code, 0) << first.err;
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(wait_until([&] { return !c.result("status")["plant"]["connected"].get<bool>(); }, 10));
  const std::size_t fds_before = open_fds(daemon.process.pid());

  constexpr int kStorm = 300;
  for (int k = 0; k < kStorm; ++k) broken_client(daemon.driver(), k);
  ASSERT_TRUE(daemon.process.alive()) << daemon.process.err();
  const json st = c.result("status");
  EXPECT_EQ(st["state"], "running");
  EXPECT_GE(st["plant"]["errors"].get<int>(), kStorm / 3) << st["plant"].dump();
  ASSERT_FALSE(st["plant"]["last_error"].is_null());

  const Finished next = run({exe("r2r-fake-driver"), "--socket", drv, "--config", daemon.config, "--operations", "8",
                             "--reconnect-delay", "0.05"},
                            d.path());
  ASSERT_EQ(next.code, 0) << next.err;
  const auto h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 12u);
  EXPECT_TRUE(contiguous(h));
  std::int64_t saved = -1;
  EXPECT_TRUE(state_decodes(daemon.state(), &saved));
  EXPECT_EQ(saved, 12);
  // Every connection of the storm was closed: the descriptor count is back where it was.
  ASSERT_TRUE(wait_until([&] { return !c.result("status")["plant"]["connected"].get<bool>(); }, 10));
  std::size_t fds_after = 0;
  EXPECT_TRUE(wait_until([&] { return (fds_after = open_fds(daemon.process.pid())) == fds_before; }, 10))
      << fds_before << " descriptors before the storm, " << fds_after << " after";
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
}

namespace {

using Replace = std::vector<std::pair<std::string, std::string>>;

// A daemon on the socket plant with the quick config plus `replace`; started and answering.
struct SocketDaemon {
  explicit SocketDaemon(const Replace& replace = {}) : daemon{d, config(replace)} {
    daemon.start({"--plant", "socket"});
    ready = daemon.ready();
  }
  std::string config(Replace replace) {
    replace.insert(replace.begin(), {{"capture_timeout: 1.0 ", "capture_timeout: 0.3 "},
                                     {"idle_timeout: 30.0 ", "idle_timeout: 3.0  "},
                                     {"fsync: true ", "fsync: false"},
                                     kPatient});
    return config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", replace);
  }
  Finished driver(const std::vector<std::string>& extra, double timeout_s = 30) {
    std::vector<std::string> argv{exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config",
                                  daemon.config, "--reconnect-delay", "0.05"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return run(argv, d.path(), timeout_s);
  }
  TempDir d;
  Daemon daemon;
  bool ready = false;
};

}  // namespace

TEST(FaultInjectionProtocol, AnImplausibleRHatIsCountedReportedAndNotUsed) {
  // 1e12 Ω would clip the whole next profile at the supply limit; 1e-12 Ω would become θ7 as it is. Both are
  // outside daemon.safety.R_hat_factor (2) around the power-up R̂: the previous R̂ is kept for operation 6.
  for (const char* value : {"1e12", "1e-12"}) {
    SCOPED_TRACE(value);
    SocketDaemon s;
    ASSERT_TRUE(s.ready) << s.daemon.process.err();
    const Finished drv = s.driver({"--operations", "10", "--r-hat-at", "5", "--r-hat", value});
    ASSERT_EQ(drv.code, 0) << drv.err;
    Control c;
    ASSERT_TRUE(c.connect(s.daemon.control()));
    const json st = c.result("status");
    EXPECT_EQ(st["counters"]["R_hat_rejected"], 1) << st["counters"].dump();
    EXPECT_GE(st["plant"]["errors"].get<int>(), 1);
    ASSERT_TRUE(st["plant"]["last_error"].is_object()) << st["plant"].dump();
    EXPECT_NE(st["plant"]["last_error"]["message"].get<std::string>().find("outside the plausible"),
              std::string::npos)
        << st["plant"]["last_error"].dump();
    EXPECT_NE(s.daemon.process.err().find("outside the plausible"), std::string::npos) << "not in the log";
    const auto h = history_on_disk(s.daemon.state());
    ASSERT_EQ(h.size(), 10u);
    EXPECT_TRUE(h[4]["R_hat_rejected"].get<bool>()) << h[4].dump();
    EXPECT_DOUBLE_EQ(h[4]["R_hat"].get<double>(), std::stod(value)) << "the record keeps what was measured";
    // Operation 6 was planned with operation 4's R̂ (θ7 = R̂ of the previous operation, §5), not with 5's.
    EXPECT_DOUBLE_EQ(h[5]["theta"][6].get<double>(), h[3]["R_hat"].get<double>()) << h[5].dump();
    EXPECT_EQ(h[5]["clipped"], 0) << h[5].dump();
    for (std::size_t k = 0; k < h.size(); ++k)
      EXPECT_EQ(h[k]["R_hat_rejected"].get<bool>(), k == 4) << h[k].dump();
    s.daemon.process.signal(SIGTERM);
    EXPECT_EQ(s.daemon.process.wait(10), 0);
  }
}

// R̂ is not taken on trust: a driver whose R̂ is 7 % low (taken on a current that had not settled, the case of a
// driver written from the protocol document alone) is disputed against what the capture shows (u_hold / i_inf of
// the held tail, daemon.safety.R_hat_tolerance 5 %), in every record that can tell, in the counter and in status;
// a correct driver never is.
TEST(FaultInjectionProtocol, AnRHatOffWhatTheCaptureShowsIsDisputed) {
  for (const char* scale : {"1", "0.93"}) {
    SCOPED_TRACE(scale);
    const bool low = std::string(scale) != "1";
    // The check asks only of an armature read closed (at rest: the hold's current is then a first-order decay).
    // While learning from θ_nom the relay mostly misses the window; after 3 misses in a row the safe profile
    // (the rated voltage for the whole window) closes it in every operation.
    SocketDaemon s(Replace{{"max_consecutive_failures: 50", "max_consecutive_failures: 3 "}});
    ASSERT_TRUE(s.ready) << s.daemon.process.err();
    const Finished drv = s.driver({"--operations", "30", "--r-hat-scale", scale});
    ASSERT_EQ(drv.code, 0) << drv.err;
    Control c;
    ASSERT_TRUE(c.connect(s.daemon.control()));
    const json st = c.result("status");
    const auto h = history_on_disk(s.daemon.state());
    ASSERT_EQ(h.size(), 30u);
    int told = 0, disputed = 0;
    for (const auto& r : h) {
      ASSERT_TRUE(r.contains("R_hat_capture") && r.contains("R_hat_disputed")) << r.dump();
      if (!r["R_hat_capture"].is_number()) continue;
      ++told;
      const double off = r["R_hat"].get<double>() / r["R_hat_capture"].get<double>() - 1.0;
      if (r["R_hat_disputed"].get<bool>()) ++disputed;
      EXPECT_EQ(r["R_hat_disputed"].get<bool>(), low) << "R_hat " << 100 * off << " % off the capture's\n" << r.dump();
      if (low) {
        EXPECT_NEAR(off, -0.07, 0.01) << r.dump();
      } else {
        EXPECT_LT(std::fabs(off), 1e-3) << r.dump();
      }
    }
    std::printf("[ info ] R_hat x %s: %d of 30 captures could tell, %d disputed\n", scale, told, disputed);
    EXPECT_GE(told, 20) << "the capture could tell in most operations";
    EXPECT_EQ(st["counters"]["R_hat_disputed"].get<int>(), disputed) << st["counters"].dump();
    EXPECT_EQ(st["R_hat_check"]["disputed"].get<int>(), disputed) << st["R_hat_check"].dump();
    // The hello's power-up R̂ (right in both runs: only the captures' are scaled) against the last capture's R_c.
    ASSERT_TRUE(st["R_hat_check"]["power_up"]["off"].is_number()) << st["R_hat_check"].dump();
    EXPECT_LT(std::fabs(st["R_hat_check"]["power_up"]["off"].get<double>()), 1e-3) << st["R_hat_check"].dump();
    if (low) {
      ASSERT_TRUE(st["R_hat_check"]["last"].is_object()) << st["R_hat_check"].dump();
      EXPECT_NE(st["R_hat_check"]["last"]["message"].get<std::string>().find("settled current"), std::string::npos)
          << st["R_hat_check"].dump();
      EXPECT_TRUE(st["R_hat_check"]["disputing"].get<bool>());
    } else {
      EXPECT_TRUE(st["R_hat_check"]["last"].is_null()) << st["R_hat_check"].dump();
    }
    s.daemon.process.signal(SIGTERM);
    EXPECT_EQ(s.daemon.process.wait(10), 0);
  }
}

// The driver's limits follow a SIGHUP reload: the new rails are told in a new welcome (the attached driver is
// asked to reconnect between two operations), and the count goes on without a gap or a repeat.
TEST(FaultInjectionProtocol, AReloadThatChangesTheRailsTellsTheDriverInANewWelcome) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  Process drv;
  drv.start({exe("r2r-fake-driver"), "--socket", s.daemon.driver().string(), "--config", s.daemon.config,
             "--reconnect-delay", "0.05", "--period", "0.02", "--give-up", "0.5", "--verbose"},
            s.d / "drv.out", s.d / "drv.err");
  Control c;
  ASSERT_TRUE(c.connect(s.daemon.control()));
  ASSERT_TRUE(wait_until([&] { return c.result("status")["operations"]["durable"].get<int>() >= 5; }, 20))
      << drv.err();
  EXPECT_NE(drv.err().find("rails -48 .. 48 V"), std::string::npos) << drv.err();
  write_text(s.daemon.config, read_text(s.daemon.config) + "\nsupply:\n  u_min: -40.0\n  u_max: 40.0\n");
  s.daemon.process.signal(SIGHUP);
  ASSERT_TRUE(wait_until([&] { return drv.err().find("rails -40 .. 40 V") != std::string::npos; }, 20))
      << drv.err() << s.daemon.process.err();
  const int after = c.result("status")["operations"]["durable"].get<int>();
  ASSERT_TRUE(wait_until([&] { return c.result("status")["operations"]["durable"].get<int>() >= after + 3; }, 20))
      << drv.err();
  EXPECT_NE(s.daemon.process.err().find("config reloaded: the driver reconnects"), std::string::npos)
      << s.daemon.process.err();
  s.daemon.process.signal(SIGTERM);
  EXPECT_EQ(s.daemon.process.wait(10), 0);
  EXPECT_EQ(drv.wait(30), 0) << drv.err();  // the daemon went away (no --operations)
  const auto h = history_on_disk(s.daemon.state());
  EXPECT_GE(h.size(), static_cast<std::size_t>(after + 3));
  EXPECT_TRUE(contiguous(h));
}

TEST(FaultInjectionProtocol, SafeRecordsCarryTheRHatInEffect) {
  // A fresh state directory on the socket plant learns its first R̂ from the driver's hello: the safe profile
  // made before it must not stay without θ7. The relay never closes, so the alarm comes after 3 operations.
  SocketDaemon s(Replace{{"max_consecutive_failures: 50", "max_consecutive_failures: 3"}});
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  const Finished drv = s.driver({"--operations", "8", "--open-from", "1"});
  ASSERT_EQ(drv.code, 0) << drv.err;
  const auto h = history_on_disk(s.daemon.state());
  ASSERT_EQ(h.size(), 8u);
  int safe = 0;
  for (const auto& r : h) {
    for (const auto& v : r["theta"]) EXPECT_TRUE(v.is_number()) << r.dump();
    if (r["kind"] != "safe") continue;
    ++safe;
    // θ7 of a safe record is the R̂ of the operation before it.
    const auto k = r["k"].get<std::size_t>();
    EXPECT_DOUBLE_EQ(r["theta"][6].get<double>(), h[k - 2]["R_hat"].get<double>()) << r.dump();
  }
  EXPECT_GE(safe, 4);
}

TEST(FaultInjectionProtocol, InFlightIsClearedWhenTheDriverGoesAway) {
  // A capture timeout long enough that only the driver's death ends operation 3 (and the driver's silence
  // until then is shorter than the idle timeout).
  SocketDaemon s(Replace{{"capture_timeout: 0.3 ", "capture_timeout: 60  "}});
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  // The driver takes operation 3's profile and goes silent; it is killed there, so it never comes back.
  Process driver;
  driver.start({exe("r2r-fake-driver"), "--socket", s.daemon.driver().string(), "--config", s.daemon.config,
                "--silent-at", "3"},
               s.d / "drv.out", s.d / "drv.err");
  Control c;
  ASSERT_TRUE(c.connect(s.daemon.control()));
  ASSERT_TRUE(wait_until([&] { return c.result("status")["plant"]["in_flight"] == 3; }, 20)) << driver.err();
  driver.signal(SIGKILL);
  driver.wait(10);
  json st;
  ASSERT_TRUE(wait_until(
      [&] {
        st = c.result("status");
        return !st["plant"]["connected"].get<bool>();
      },
      20));
  EXPECT_EQ(st["plant"]["in_flight"], 0) << st["plant"].dump();
  EXPECT_EQ(st["operations"]["durable"], 2);
}

namespace {

// A raw driver connection: frames built with the protocol's own writer.
class RawDriver {
 public:
  explicit RawDriver(const fs::path& socket) : writer_(800) {
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, socket.c_str(), sizeof a.sun_path - 1);
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) ::close(fd_), fd_ = -1;
  }
  ~RawDriver() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool connected() const { return fd_ >= 0; }
  bool hello() {
    r2r::daemon::proto::Hello h;
    h.power_up_R_hat = 50.0;  // near the configured device's R (a far-off one is refused)
    h.name = "raw test driver";
    return r2r::daemon::proto::send_frame(fd_, writer_.hello(h), r2r::daemon::proto::monotonic_ms() + 2000);
  }
  // The type of the next frame, or -1 when the daemon closed the connection (or nothing came in timeout_s).
  int next_type(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      r2r::daemon::proto::Frame f;
      r2r::daemon::proto::FrameError e;
      if (reader_.next(&f, &e)) return f.type;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const auto r = reader_.read_from(fd_);
      if (r == r2r::daemon::proto::FrameReader::Read::closed || r == r2r::daemon::proto::FrameReader::Read::error)
        return reader_.next(&f, &e) ? f.type : -1;
    }
    return -1;
  }

 private:
  int fd_ = -1;
  r2r::daemon::proto::FrameWriter writer_;
  r2r::daemon::proto::FrameReader reader_;
};

}  // namespace

TEST(FaultInjectionProtocol, ASecondHelloIsAPlantError) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(s.daemon.control()));
  const int errors_before = c.result("status")["plant"]["errors"].get<int>();
  RawDriver raw(s.daemon.driver());
  ASSERT_TRUE(raw.connected());
  ASSERT_TRUE(raw.hello());
  ASSERT_EQ(raw.next_type(10), static_cast<int>(r2r::daemon::proto::Type::welcome));
  ASSERT_TRUE(raw.hello());
  int type = 0;
  while ((type = raw.next_type(10)) >= 0 && type != static_cast<int>(r2r::daemon::proto::Type::fault)) {
  }
  EXPECT_EQ(type, static_cast<int>(r2r::daemon::proto::Type::fault));
  EXPECT_EQ(raw.next_type(10), -1) << "the connection is closed after the fault";
  json st;
  ASSERT_TRUE(wait_until(
      [&] {
        st = c.result("status");
        return !st["plant"]["connected"].get<bool>();
      },
      10));
  EXPECT_EQ(st["plant"]["errors"].get<int>(), errors_before + 1) << st["plant"].dump();
  EXPECT_NE(st["plant"]["last_error"]["message"].get<std::string>().find("second hello"), std::string::npos)
      << st["plant"].dump();
}

TEST(FaultInjectionProtocol, APeerThatIsNotTheDriverUserOrGroupIsRefused) {
  // Whoever can connect to the driver socket is not a driver yet: the kernel's record of the peer must be
  // daemon.driver.user or in daemon.driver.group. Ids no account has, so the test's own uid is neither.
  SocketDaemon s(Replace{{"max_unacked: 4", "max_unacked: 4\n    user: \"4000000001\"\n    group: \"4000000002\""}});
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  const Finished refused = s.driver({"--operations", "3", "--give-up", "0.5"});
  EXPECT_EQ(refused.code, 4) << refused.err;
  EXPECT_NE(refused.err.find("refused by the daemon (refused)"), std::string::npos) << refused.err;
  Control c;
  ASSERT_TRUE(c.connect(s.daemon.control()));
  const json st = c.result("status");
  EXPECT_GE(st["plant"]["refused"].get<int>(), 1) << st["plant"].dump();
  EXPECT_FALSE(st["plant"]["connected"].get<bool>());
  EXPECT_EQ(st["operations"]["durable"], 0);
  const std::string message = st["plant"]["last_error"]["message"].get<std::string>();
  EXPECT_NE(message.find("uid " + std::to_string(::getuid())), std::string::npos) << message;
  EXPECT_NE(message.find("pid "), std::string::npos) << message;
  // Logged once for the burst of retries (at most one line per 10 s), counted each time.
  const std::string log = s.daemon.process.err();
  std::size_t lines = 0;
  for (std::size_t at = log.find("refused a driver connection"); at != std::string::npos;
       at = log.find("refused a driver connection", at + 1))
    ++lines;
  EXPECT_EQ(lines, 1u) << log;
  s.daemon.process.signal(SIGTERM);
  EXPECT_EQ(s.daemon.process.wait(10), 0);
}

TEST(FaultInjectionProtocol, TheDriverUserOrGroupMayAttach) {
  // The same daemon.driver.* keys naming this process's own user: accepted.
  SocketDaemon s(Replace{{"max_unacked: 4", "max_unacked: 4\n    user: \"" + std::to_string(::getuid()) +
                                          "\"\n    group: \"4000000002\""}});
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  const Finished drv = s.driver({"--operations", "3"});
  EXPECT_EQ(drv.code, 0) << drv.err;
  EXPECT_EQ(history_on_disk(s.daemon.state()).size(), 3u);
}
