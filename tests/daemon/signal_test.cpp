// SIGTERM while a driver's capture is in flight: r2rd waits for that capture, stores it, acknowledges it and
// exits 0; the driver reconnects to the next r2rd and the count goes on without a gap or a repeat. (SIGHUP with
// a broken config: lifecycle_test.cpp; SIGKILL at random instants: crash_test.cpp.)
#include "daemon_test_support.hpp"
#include "state_check.hpp"

using namespace r2r::daemon_test;

TEST(Signals, SigtermDuringACaptureFinishesThatOperationAndTheNextDaemonContinues) {
  TempDir d;
  const std::string config =
      config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", {{"fsync: true ", "fsync: false"}});
  Daemon daemon{d, config};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  constexpr int kOperations = 30;
  // --realtime: each capture takes as long as the window and the pull-in pulse, so that a profile is out
  // most of the time and the signal lands while the relay is (simulated to be) switching.
  Process driver;
  driver.start({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", config, "--operations",
                std::to_string(kOperations), "--realtime", "--reconnect-delay", "0.05", "--give-up", "30"},
               d / "driver.out", d / "driver.err");
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  std::int64_t in_flight = 0;
  ASSERT_TRUE(wait_until(
      [&] {
        const json st = c.result("status");
        in_flight = st["plant"]["in_flight"].get<std::int64_t>();
        return st["operations"]["durable"].get<int>() >= 5 && in_flight > 0;
      },
      20))
      << daemon.process.err();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(15), 0) << daemon.process.err();
  const std::string log = daemon.process.err();
  EXPECT_EQ(log.find("in flight ("), std::string::npos) << "the operation in flight was abandoned:\n" << log;
  std::int64_t saved = -1;
  ASSERT_TRUE(state_decodes(daemon.state(), &saved));
  EXPECT_GE(saved, in_flight) << "operation " << in_flight << " was in flight at the signal and is not saved";
  auto h = history_on_disk(daemon.state());
  EXPECT_EQ(static_cast<std::int64_t>(h.size()), saved);
  EXPECT_TRUE(contiguous(h));

  daemon.start({"--plant", "socket"});
  ASSERT_EQ(driver.wait(60), 0) << driver.err() << daemon.process.err();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), static_cast<std::size_t>(kOperations));
  EXPECT_TRUE(contiguous(h));
  for (const auto& r : h) EXPECT_TRUE(r["told"].get<bool>() || r["kind"] == "late") << r.dump();
}
