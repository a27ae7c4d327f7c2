// The two front ends of the operation pipeline (docs/architecture.md): r2rd on its built-in simulated relay and
// `r2r-sim run` on the same config write the same numbers, bit for bit, for every field they share: what the
// pipeline read of the armature, R̂ and the metrics of each operation, and the θ̂ each strategy was given. For both
// shipped configs, R2R-IM (configs/r2rd.yaml) and R2R-DM (configs/r2rd-dm.yaml), in voltage actuation; flux
// actuation is compared in flux_actuation_test.cpp.
#include "daemon_test_support.hpp"
#include "front_end_support.hpp"

using namespace r2r::daemon_test;

namespace {

constexpr int kOperations = 60;

// r2rd's history of `operations` back-to-back operations under `config`, every one playing the strategy's ask.
std::vector<json> r2rd_history(TempDir& d, const std::string& config, int operations) {
  Daemon daemon{d, config};
  daemon.start({"--operations", std::to_string(operations)});
  EXPECT_EQ(daemon.process.wait(120), 0) << daemon.process.err();
  std::vector<json> h = history_on_disk(daemon.state());
  EXPECT_TRUE(contiguous(h));
  return h;
}

void expect_front_ends_agree(const char* shipped, const char* name) {
  TempDir d;
  const std::string config = config_from(source(shipped), d / name,
                                         {kPatient,
                                          {"trigger: periodic", "trigger: continuous"},
                                          {"fsync: true ", "fsync: false"}});
  const std::vector<json> h = r2rd_history(d, config, kOperations);
  ASSERT_EQ(h.size(), static_cast<std::size_t>(kOperations));
  const auto rows = r2r_sim_run(d, config, kOperations, "voltage");
  ASSERT_EQ(rows.size(), h.size());
  expect_records_match(h, rows, {"J", "v_c", "v_c_first", "t_c_error", "t_near_error", "nrmse_z", "R_hat"});
  int closed = 0;
  for (std::size_t k = 0; k < h.size(); ++k) {
    SCOPED_TRACE("operation " + std::to_string(k + 1));
    EXPECT_EQ(h[k]["closed"].get<bool>(), rows[k].at("closed_in_window") == 1.0);
    EXPECT_EQ(h[k]["failure"].get<bool>(), rows[k].at("failure") == 1.0);
    closed += h[k]["closed"].get<bool>() ? 1 : 0;
  }
  // The armature closes in the window in some operations: `closed` is not compared on all-false records only.
  EXPECT_GT(closed, 0);
}

}  // namespace

TEST(FrontEnds, R2rdAndR2rSimRunWriteTheSameOperationsUnderR2rIm) {
  expect_front_ends_agree("configs/r2rd.yaml", "im.yaml");
}

TEST(FrontEnds, R2rdAndR2rSimRunWriteTheSameOperationsUnderR2rDm) {
  expect_front_ends_agree("configs/r2rd-dm.yaml", "dm.yaml");
}

// The measurement chain through both front ends (docs/driver-protocol.md, "The driver's chain"): r2r-fake-driver
// on a plant with a 0.5 V drop, a 2 mA offset and a 50 kHz filter reports them in its hello, r2rd's config
// writes no model.chain; `r2r-sim run` has them in model.chain. The same chain in the model: the same records.
TEST(FrontEnds, AChainReportedInTheHelloIsTheConfiguredChainOfR2rSimRun) {
  TempDir d;
  constexpr int kChained = 20;
  const char* plant = "plant:\n  effects:\n    driver: {drop: 0.5}\n    current_sensor: {offset: 2.0e-3, cutoff: 50000}\n";
  const std::string driver_config =
      config_from(source("configs/r2rd.yaml"), d / "drv.yaml",
                  {kPatient, {"mapping: stops ", std::string(plant) + "mapping: stops "}, {"fsync: true ", "fsync: false"}});
  const std::string sim_config = config_from(
      source("configs/r2rd.yaml"), d / "sim.yaml",
      {kPatient,
       {"mapping: stops ", std::string(plant) +
                               "model:\n  chain:\n    driver: {drop: 0.5}\n"
                               "    current_sensor: {offset: 2.0e-3, cutoff: 50000}\nmapping: stops "},
       {"fsync: true ", "fsync: false"}});
  Daemon daemon{d, driver_config};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const Finished drv = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", driver_config,
                            "--operations", std::to_string(kChained), "--report-chain"},
                           d.path(), 120);
  ASSERT_EQ(drv.code, 0) << drv.err;
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  const json status = c.result("status");
  EXPECT_EQ(status["chain"]["in_use"], "current_sensor(offset=0.002 A, cutoff=50000 Hz) driver(drop=0.5 V)")
      << status["chain"].dump();
  EXPECT_EQ(status["chain"]["sources"],
            "current_sensor.offset=driver current_sensor.cutoff=driver driver.drop=driver");
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), static_cast<std::size_t>(kChained));
  const auto rows = r2r_sim_run(d, sim_config, kChained, "voltage");
  expect_records_match(h, rows, {"J", "R_hat"});
}
