// Flux actuation in r2rd (docs/daemon.md, "Flux actuation"; docs/driver-protocol.md, "Flux actuation"): on the
// built-in simulated relay the daemon plays each profile's flux reference through the simulated driver's flux
// loop, as `r2r-sim run` does, and over the driver socket it serves flux profiles to a driver that says it tracks
// flux (r2r-fake-driver runs the same loop), so that both plants' records are those of `r2r-sim run` on the same
// config, bit for bit. A driver that cannot track flux is refused with the reason; one that knows nothing of flux
// keeps working in voltage actuation.
#include <cmath>

#include "daemon_test_support.hpp"
#include "front_end_support.hpp"

using namespace r2r::daemon_test;

namespace {

constexpr int kOperations = 40;

// configs/r2rd.yaml in flux actuation with the simulator's `trigger`; every operation plays the strategy's ask
// (kPatient).
std::string flux_config(TempDir& d, const std::string& name, const std::string& trigger) {
  return config_from(source("configs/r2rd.yaml"), d / name,
                     {kPatient,
                      {"mapping: stops ", "actuation: flux\nmapping: stops "},
                      {"trigger: periodic", "trigger: " + trigger},
                      {"fsync: true ", "fsync: false"}});
}

}  // namespace

TEST(FluxActuationDaemon, TheSimulatedRelaysRecordsAreThoseOfR2rSimRun) {
  TempDir d;
  const std::string config = flux_config(d, "flux.yaml", "manual");
  Daemon daemon{d, config};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  const json r = c.call("operate", {{"n", kOperations}}, 120);
  ASSERT_TRUE(r.contains("result")) << r.dump();
  EXPECT_EQ(r["result"]["count"], kOperations);
  const json status = c.result("status");
  EXPECT_EQ(status["plant"]["actuation"], "flux") << status["plant"].dump();
  EXPECT_EQ(status["plant"]["errors"], 0) << status["plant"].dump();
  EXPECT_EQ(status["plant"]["allocations"], 0) << "the plant thread allocated on its path";
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  EXPECT_NE(read_text(d / "r2rd.err").find("actuation: flux"), std::string::npos) << "the start logs the mode";
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), static_cast<std::size_t>(kOperations));
  ASSERT_TRUE(contiguous(h));

  const auto rows = r2r_sim_run(d, config, kOperations, "flux");
  expect_records_match(h, rows, {"J", "v_c", "v_c_first", "t_c_error", "t_near_error", "nrmse_z", "R_hat"});
  int clipped = 0;
  for (const json& rec : h) clipped += rec["clipped"].get<int>();
  RecordProperty("clipped_samples", clipped);

  // And flux actuation is not voltage actuation: the first operation (θ_nom) differs from the voltage run's.
  const std::string voltage = config_from(source("configs/r2rd.yaml"), d / "voltage.yaml", {});
  const auto vrows = r2r_sim_run(d, voltage, 1, "voltage", "sim-voltage");
  ASSERT_EQ(vrows.size(), 1u);
  EXPECT_NE(vrows[0].at("J"), number_of(h[0]["J"]));
  EXPECT_NE(vrows[0].at("nrmse_z"), number_of(h[0]["nrmse_z"]));
}

// Over the driver socket: r2r-fake-driver runs the same FluxLoop on the same simulated relay, with the R̂ the
// daemon sends in each flux profile, so the driver plant lands exactly like the built-in one.
TEST(FluxActuationDaemon, TheFakeDriversRecordsAreThoseOfR2rSimRun) {
  TempDir d;
  const std::string config = flux_config(d, "flux.yaml", "periodic");
  Daemon daemon{d, config};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const Finished drv = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", config,
                            "--operations", std::to_string(kOperations)},
                           d.path(), 120);
  ASSERT_EQ(drv.code, 0) << drv.err;
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  const json status = c.result("status");
  EXPECT_EQ(status["plant"]["actuation"], "flux") << status["plant"].dump();
  EXPECT_EQ(status["plant"]["errors"], 0) << status["plant"].dump();
  EXPECT_EQ(status["plant"]["allocations"], 0) << "the plant thread allocated on its path";
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), static_cast<std::size_t>(kOperations));
  ASSERT_TRUE(contiguous(h));
  const auto rows = r2r_sim_run(d, config, kOperations, "flux");
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(kOperations));
  // A driver measures no z(t): NRMSE_z and the contact times are not in its records; the impact speed is not
  // measured by this config's sensor.
  expect_records_match(h, rows, {"J", "R_hat"});
}

TEST(FluxActuationDaemon, ADriverWithoutAFluxLoopIsRefusedNamingTheConfigKey) {
  TempDir d;
  const std::string config = flux_config(d, "flux.yaml", "periodic");
  Daemon daemon{d, config};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const Finished drv = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", config,
                            "--operations", "3", "--voltage-only", "--give-up", "2"},
                           d.path(), 30);
  EXPECT_EQ(drv.code, 5) << drv.err;
  EXPECT_NE(drv.err.find("capability"), std::string::npos) << drv.err;
  EXPECT_NE(drv.err.find(config + ": actuation: flux needs a driver that tracks a flux reference"),
            std::string::npos)
      << drv.err;
  EXPECT_NE(drv.err.find("set actuation: voltage"), std::string::npos) << drv.err;
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  const json status = c.result("status");
  EXPECT_EQ(status["operations"]["durable"], 0);
  EXPECT_GE(status["plant"]["errors"].get<int>(), 1);
  EXPECT_EQ(status["plant"]["connected"], false);
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  EXPECT_NE(read_text(d / "r2rd.err").find("actuation: flux needs a driver"), std::string::npos)
      << "the refusal is in the daemon's log too";
}

// A driver that knows nothing of flux (no flag in its hello, voltage profiles only) under the default voltage
// actuation: nothing changes for it; its records are those of a flux-capable driver.
TEST(FluxActuationDaemon, AVoltageOnlyDriverKeepsWorkingInVoltageActuation) {
  TempDir d;
  std::vector<std::vector<json>> histories;
  for (const bool voltage_only : {true, false}) {
    TempDir run_dir;
    const std::string config = config_from(source("configs/r2rd.yaml"), run_dir / "r2rd.yaml",
                                           {kPatient, {"fsync: true ", "fsync: false"}});
    Daemon daemon{run_dir, config};
    daemon.start({"--plant", "socket"});
    ASSERT_TRUE(daemon.ready()) << daemon.process.err();
    std::vector<std::string> argv{exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", config,
                                  "--operations", "20"};
    if (voltage_only) argv.push_back("--voltage-only");
    const Finished drv = run(argv, run_dir.path(), 60);
    EXPECT_EQ(drv.code, 0) << drv.err;
    Control c;
    ASSERT_TRUE(c.connect(daemon.control()));
    EXPECT_EQ(c.result("status")["plant"]["actuation"], "voltage");
    daemon.process.signal(SIGTERM);
    EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
    histories.push_back(history_on_disk(daemon.state()));
    ASSERT_EQ(histories.back().size(), 20u);
  }
  for (std::size_t k = 0; k < 20; ++k) {
    EXPECT_EQ(histories[0][k]["J"], histories[1][k]["J"]) << "operation " << k + 1;
    EXPECT_EQ(histories[0][k]["x"], histories[1][k]["x"]) << "operation " << k + 1;
  }
}

// The capture of a flux profile must say what the loop applied (the strategies are told that voltage): one
// without it is rejected with the reason, the operation served again, and each operation counted once.
TEST(FluxActuationDaemon, ACaptureWithoutTheAppliedVoltageIsRejectedAndServedAgain) {
  TempDir d;
  const std::string config = flux_config(d, "flux.yaml", "periodic");
  Daemon daemon{d, config};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const Finished drv = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", config,
                            "--operations", "8", "--no-voltage-at", "5"},
                           d.path(), 60);
  ASSERT_EQ(drv.code, 0) << drv.err;
  EXPECT_NE(drv.err.find("injecting 'no_voltage'"), std::string::npos) << drv.err;
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  const json st = c.result("status");
  EXPECT_EQ(st["operations"]["durable"], 8) << st.dump(1);
  ASSERT_FALSE(st["plant"]["last_error"].is_null()) << st["plant"].dump();
  EXPECT_NE(st["plant"]["last_error"]["message"].get<std::string>().find("must carry the voltage the driver applied"),
            std::string::npos)
      << st["plant"]["last_error"].dump();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 8u);
  EXPECT_TRUE(contiguous(h));
  EXPECT_EQ(h[4]["attempts"], 2) << h[4].dump();
  for (const json& r : h) EXPECT_TRUE(r["told"].get<bool>()) << r.dump();
}
