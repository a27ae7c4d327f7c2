// Fault injection through r2r-fake-driver: a timeout, a disconnect in the middle of a capture, NaN samples, a
// short capture, a corrupt frame, a duplicate capture, a wrong protocol version. Each time the daemon stays
// up, reports the error, and the operation count is continuous after the recovery (each operation once).
#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

struct Fault {
  const char* name;
  std::vector<std::string> flags;
  const char* reported;  // in status.plant.last_error.message ("" : a duplicate, counted instead)
};

class FaultInjection : public ::testing::TestWithParam<Fault> {};

std::string quick_config(TempDir& d) {
  // A short capture timeout keeps the timeout case fast; everything else is the shipped config.
  return config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml",
                     {{"capture_timeout: 1.0 ", "capture_timeout: 0.3 "}, {"fsync: true ", "fsync: false"}});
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
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  EXPECT_TRUE(contiguous(history_on_disk(daemon.state())));
}

INSTANTIATE_TEST_SUITE_P(
    Faults, FaultInjection,
    ::testing::Values(Fault{"timeout", {"--timeout-at", "5"}, "timeout"},
                      Fault{"disconnect", {"--disconnect-at", "5"}, "connection lost"},
                      Fault{"nan", {"--nan-at", "5"}, "non-finite current"},
                      Fault{"short", {"--short-at", "5"}, "short or long capture"},
                      Fault{"corrupt", {"--corrupt-at", "5"}, "CRC mismatch"},
                      Fault{"duplicate", {"--duplicate-at", "5"}, ""}),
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
  Process slow;
  slow.start({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", daemon.config, "--period",
              "0.2", "--operations", "5"},
             d / "slow.out", d / "slow.err");
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(wait_until([&] { return c.result("status")["plant"]["connected"].get<bool>(); }, 5));
  const Finished second = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", daemon.config,
                          "--operations", "1", "--give-up", "0.3"},
                         d.path());
  EXPECT_NE(second.code, 0);
  EXPECT_NE(second.err.find("another driver is attached"), std::string::npos) << second.err;
  EXPECT_EQ(slow.wait(20), 0) << slow.err();
  EXPECT_TRUE(contiguous(history_on_disk(daemon.state())));
}

TEST(FaultInjectionProtocol, AProfileNotReadyInTimeIsServedLateAndNotTold) {
  // A driver that asks for the next profile before the previous capture is even acknowledged (pipeline 2)
  // often finds the next ask not computed yet: the best θ̂ is served, flagged late, and not told.
  TempDir d;
  Daemon daemon{d, quick_config(d)};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const Finished drv = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", daemon.config,
                       "--operations", "60", "--pipeline", "2"},
                      d.path(), 30);
  ASSERT_EQ(drv.code, 0) << drv.err;
  const auto h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 60u);
  EXPECT_TRUE(contiguous(h));
  int late = 0, told = 0;
  for (const auto& r : h) {
    if (r["kind"] == "late") {
      ++late;
      EXPECT_FALSE(r["told"].get<bool>());
      EXPECT_TRUE(r["J"].is_number());  // computed against the prediction of what was played
    }
    told += r["told"].get<bool>() ? 1 : 0;
  }
  EXPECT_GT(late, 0);
  EXPECT_EQ(told + late, 60);
}
