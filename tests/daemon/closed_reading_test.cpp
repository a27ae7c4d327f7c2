// What r2rd knows of the armature (§11 "What a real driver can know"): the record's `closed_read`, which the
// strategy is told and the safety alarm counts, is the closed detector's verdict on the current, on the built-in
// simulated relay (whose own state stays in the record as `closed`, the ground truth) and for a driver without
// a position sensor; a driver that reports a closed flag is believed.
#include <gtest/gtest.h>

#include <cmath>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

using Replace = std::vector<std::pair<std::string, std::string>>;

double number_of(const json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }

// A 3 V supply (and pull-in pulse): the flat profile is clipped everywhere and the armature stays at the open
// stop. The alarm after 3 such operations.
const Replace kWeakSupply{{"mapping: stops ",
                           "supply: {u_min: -3.0, u_max: 3.0}\npull_in: {rated_voltage: 3.0}\nmapping: stops "},
                          {"max_consecutive_failures: 50", "max_consecutive_failures: 3 "}};

// The realistic bundle's current sensor (§11.4): 1 mA of white noise and a 12-bit ADC over ±1 A.
const std::pair<std::string, std::string> kNoisySensor{
    "mapping: stops ", "plant: {sensor: {current_sigma: 1.0e-3, adc: true}}\nmapping: stops "};

std::string sim_config(TempDir& d, Replace extra = {}, const std::string& shipped = "configs/r2rd.yaml") {
  extra.insert(extra.begin(), {kPatient, {"trigger: periodic", "trigger: manual"}, {"fsync: true ", "fsync: false"}});
  return config_from(source(shipped), d / "r2rd.yaml", extra);
}

std::vector<json> operate_sim(TempDir& d, const std::string& config, int n) {
  Daemon daemon{d, config};
  daemon.start();
  const bool ready = daemon.ready();
  EXPECT_TRUE(ready) << daemon.process.err();
  if (!ready) return {};
  Control c;
  EXPECT_TRUE(c.connect(daemon.control()));
  const json r = c.call("operate", {{"n", n}}, 120);
  EXPECT_TRUE(r.contains("result")) << r.dump();
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  return history_on_disk(daemon.state());
}

}  // namespace

TEST(ClosedReading, OnTheSimulatedRelayTheDetectorReadsWhatTheSimulatorKnows) {
  // configs/r2rd.yaml's device 3 from θ_nom: its first operations land late (not closed at t_f), later ones on
  // time, so both verdicts occur. The detector judges the gap averaged over the window's last 32 samples
  // (0.32 ms) through the identified reading model, the simulator the contact at t_f: they may differ only for
  // an armature that landed (or bounced) late in the window, which the detector then reads near the stop (within
  // half the stroke), closed or not.
  TempDir d;
  const std::vector<json> h = operate_sim(d, sim_config(d), 40);
  ASSERT_EQ(h.size(), 40u);
  int closed = 0, open = 0, late = 0;
  for (const json& r : h) {
    ASSERT_TRUE(r["closed"].is_boolean()) << r.dump();       // the ground truth
    ASSERT_TRUE(r["closed_read"].is_boolean()) << r.dump();  // what r2rd read off the current
    (r["closed"].get<bool>() ? closed : open)++;
    if (r["closed_read"] == r["closed"]) continue;
    ++late;
    EXPECT_GT(number_of(r["t_c_error"]), 0.0) << r.dump();  // landed after t_ref
    EXPECT_GE(r["impacts"].get<int>(), 1) << r.dump();       // reached the stop in the window
    EXPECT_LT(number_of(r["gap_read"]), 0.5) << r.dump();
  }
  EXPECT_GT(closed, 0);
  EXPECT_GT(open, 0);
  EXPECT_LE(late, 8) << "of 40";
  RecordProperty("late_landings_read_otherwise", late);
}

// A relay that does not pull in (the 3 V supply) enters the safe profile after 3 operations read "not closed",
// whatever strategy runs (R2R-DM's θ̂ is no model of the current) and under the realistic sensor's noise too: the
// first operation is read through the model its own held-open samples identify, an open armature's reading is
// insensitive to the saturation parameters that noise leaves uncertain.
class ClosedReadingWeakSupply : public ::testing::TestWithParam<std::tuple<const char*, bool>> {};

TEST_P(ClosedReadingWeakSupply, TheAlarmComesAfterThreeOperationsReadOpen) {
  const auto [shipped, noisy] = GetParam();
  TempDir d;
  Replace replace = kWeakSupply;
  if (noisy) replace.push_back(kNoisySensor);
  const std::vector<json> h = operate_sim(d, sim_config(d, replace, shipped), 6);
  ASSERT_EQ(h.size(), 6u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(h[k]["kind"], "planned") << h[k].dump();
    EXPECT_EQ(h[k]["closed_read"], false) << h[k].dump();
    EXPECT_EQ(h[k]["closed"], false) << h[k].dump();
  }
  for (std::size_t k = 3; k < 6; ++k) EXPECT_EQ(h[k]["kind"], "safe") << h[k].dump();
}

TEST(ClosedReading, AResetIsFollowedByFreshReadingsNotByTheStaleEvidence) {
  // After the alarm, `reset` clears it and the count: the next operations are planned again and read afresh, and
  // the safe profile returns only after another 3 operations read open (the relay still does not pull in).
  TempDir d;
  Daemon daemon{d, sim_config(d, kWeakSupply, "configs/r2rd-dm.yaml")};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  // Status shows the reading's model: nothing identified before the first operation, then identified and trusted
  // (a quiet sensor: the held-open fit's residual is the integrator's, far below a µA).
  const json before = c.result("status");
  EXPECT_EQ(before["reading"]["known"], false) << before["reading"].dump();
  EXPECT_TRUE(before["reading"]["residual"].is_null()) << before["reading"].dump();
  ASSERT_TRUE(c.call("operate", {{"n", 4}}, 120).contains("result"));
  const json after = c.result("status");
  EXPECT_EQ(after["reading"]["trusted"], true) << after["reading"].dump();
  EXPECT_LT(after["reading"]["residual"].get<double>(), 1e-6) << after["reading"].dump();
  EXPECT_GT(after["reading"]["theta"]["8"].get<double>(), 0.0) << after["reading"].dump();
  // The played θ̂ against it: R2R-DM's θ̂ is θ_nom's neighbourhood here (3 operations), the device within ±5 %.
  EXPECT_NEAR(after["reading"]["strategy_ratio"]["8"].get<double>(), 1.0, 0.2) << after["reading"].dump();
  ASSERT_TRUE(c.call("reset", json::object(), 30).contains("result"));
  ASSERT_TRUE(c.call("operate", {{"n", 4}}, 120).contains("result"));
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 8u);
  const std::vector<std::string> kinds{"planned", "planned", "planned", "safe", "planned", "planned", "planned", "safe"};
  for (std::size_t k = 0; k < h.size(); ++k) {
    EXPECT_EQ(h[k]["kind"], kinds[k]) << "operation " << k + 1 << ": " << h[k].dump();
    if (kinds[k] == "planned") {
      EXPECT_EQ(h[k]["closed_read"], false) << h[k].dump();
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Configs, ClosedReadingWeakSupply,
                         ::testing::Combine(::testing::Values("configs/r2rd.yaml", "configs/r2rd-dm.yaml"),
                                            ::testing::Bool()),
                         [](const ::testing::TestParamInfo<std::tuple<const char*, bool>>& i) {
                           return std::string(std::string(std::get<0>(i.param)).find("-dm") != std::string::npos
                                                  ? "R2rDm"
                                                  : "R2rIm") +
                                  (std::get<1>(i.param) ? "NoisySensor" : "ExactSensor");
                         });

TEST(ClosedReading, ADriverWithoutAClosedFlagIsReadOffItsCurrent) {
  // r2r-fake-driver --no-closed-flag: no position sensor. Its relay is the built-in one, so r2rd's readings are
  // those it makes on the simulated relay, operation by operation; the record has no `closed` (nobody measured
  // it). With the weak supply the alarm comes after 3 operations read open.
  TempDir sim_dir;
  const std::vector<json> sim = operate_sim(sim_dir, sim_config(sim_dir), 40);
  ASSERT_EQ(sim.size(), 40u);
  for (bool weak : {false, true}) {
    SCOPED_TRACE(weak ? "3 V supply" : "shipped supply");
    TempDir d;
    Replace replace{kPatient, {"fsync: true ", "fsync: false"}};
    if (weak) replace.insert(replace.end(), kWeakSupply.begin(), kWeakSupply.end());
    Daemon daemon{d, config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", replace)};
    daemon.start({"--plant", "socket"});
    ASSERT_TRUE(daemon.ready()) << daemon.process.err();
    const Finished drv = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config",
                              daemon.config, "--operations", "40", "--no-closed-flag"},
                             d.path(), 120);
    ASSERT_EQ(drv.code, 0) << drv.err;
    daemon.process.signal(SIGTERM);
    ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
    const std::vector<json> h = history_on_disk(daemon.state());
    ASSERT_EQ(h.size(), 40u);
    int safe = 0;
    for (std::size_t k = 0; k < h.size(); ++k) {
      const json& r = h[k];
      EXPECT_TRUE(r["closed"].is_null()) << r.dump();
      if (r["kind"] == "safe") {
        ++safe;
        continue;
      }
      ASSERT_TRUE(r["closed_read"].is_boolean()) << r.dump();
      if (weak) {
        EXPECT_FALSE(r["closed_read"].get<bool>()) << r.dump();
      } else {
        EXPECT_EQ(r["closed_read"], sim[k]["closed_read"]) << "operation " << k + 1;
      }
    }
    EXPECT_EQ(safe, weak ? 37 : 0);
  }
}

// The shipped configs, 2000 operations back to back each: never the safe profile. R2R-DM adapts θ̂ for v_c and its
// θ̂ is no model of the current: read through it, its soft landings were read "not closed" 50 times in a row and
// the relay was latched into 30 V slams (1821 of 2000 operations). The reading is through the model identified
// where the armature is held open, whatever strategy runs.
// Under AddressSanitizer + UndefinedBehaviorSanitizer r2rd's arithmetic runs ~30× slower (the reading model's
// refit, every operation): there the shipped configs run 400 operations, past the ~180 at which R2R-DM's
// latching once began, instead of the 2000 of the goal.
#if defined(__SANITIZE_ADDRESS__)
constexpr int kShippedOperations = 400;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr int kShippedOperations = 400;
#else
constexpr int kShippedOperations = 2000;
#endif
#else
constexpr int kShippedOperations = 2000;
#endif

class ClosedReadingShipped : public ::testing::TestWithParam<std::tuple<const char*, bool>> {};

TEST_P(ClosedReadingShipped, TwoThousandOperationsNeverEnterTheSafeProfile) {
  // With the noisy sensor a closed armature's reading is mostly not known (noise leaves the saturation parameters
  // uncertain by a few %, which moves it by tenths of the stroke; ReadingModel::read); the alarm counts only known
  // readings, and they must be right. (The weak supply's tests show that open armatures are read under noise.)
  const auto [shipped, noisy] = GetParam();
  TempDir d;
  Replace replace{kPatient, {"trigger: periodic", "trigger: continuous"}, {"fsync: true ", "fsync: false"}};
  if (noisy) replace.push_back(kNoisySensor);
  const std::string config = config_from(source(shipped), d / "shipped.yaml", replace);
  Daemon daemon{d, config};
  daemon.start({"--operations", std::to_string(kShippedOperations)});
  ASSERT_EQ(daemon.process.wait(600), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), static_cast<std::size_t>(kShippedOperations));
  int safe = 0, read = 0, wrong = 0, open = 0;
  for (const json& r : h) {
    safe += r["kind"] == "safe" ? 1 : 0;
    open += r["closed"] == false ? 1 : 0;
    if (!r["closed_read"].is_boolean()) continue;
    ++read;
    wrong += r["closed_read"] != r["closed"] ? 1 : 0;
  }
  EXPECT_EQ(safe, 0);
  EXPECT_FALSE(h.back()["alarm"].get<bool>()) << h.back().dump();
  if (!noisy) {
    EXPECT_GT(read, kShippedOperations - kShippedOperations / 200);
  }
  // The readings that differ from the simulator's contact at t_f are late landings of the first few hundred
  // operations (the detector averages the window's last 32 samples; OnTheSimulatedRelayTheDetectorReads...):
  // 8 in 400 and 9 in 2000 with configs/r2rd-dm.yaml.
  EXPECT_LE(wrong, 20) << "of " << read << " readings against the simulator's truth";
  RecordProperty("known_readings", read);
  RecordProperty("wrong_readings", wrong);
  std::printf("%s%s: %d of %d readings known, %d wrong, %d not closed (truth)\n", shipped,
              noisy ? " + noisy sensor" : "", read, kShippedOperations, wrong, open);
}

INSTANTIATE_TEST_SUITE_P(Configs, ClosedReadingShipped,
                         ::testing::Values(std::make_tuple("configs/r2rd-dm.yaml", false),
                                           std::make_tuple("configs/r2rd.yaml", false),
                                           std::make_tuple("configs/r2rd-dm.yaml", true)),
                         [](const ::testing::TestParamInfo<std::tuple<const char*, bool>>& i) {
                           return std::string(i.index == 1 ? "R2rIm" : "R2rDm") +
                                  (std::get<1>(i.param) ? "NoisySensor" : "");
                         });

// A 2 mA sensor offset the config does not describe (model.chain says nothing: offset 0): the captures read it
// before any current flows, and r2rd says so where an operator looks: a `plant` event (`chain_contradicted`, a
// journal warning) once, every record's `chain_contradiction`, and status.chain.contradiction.
TEST(ClosedReading, ASensorOffsetTheConfigDoesNotDescribeIsSaidInTheEventTheRecordsAndStatus) {
  TempDir d;
  Daemon daemon{d, sim_config(d, {{"mapping: stops ",
                                   "plant: {effects: {current_sensor: {offset: 2.0e-3}}}\nmapping: stops "}})};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(c.result("subscribe", {{"events", {"plant"}}}).is_object());
  ASSERT_TRUE(c.call("operate", {{"n", 5}}, 120).contains("result"));
  const json st = c.result("status");  // the events of operations 1..4 came before this reply
  EXPECT_TRUE(st["chain"]["contradiction"].is_string()) << st["chain"].dump();
  int contradicted = 0;
  for (const json& e : c.events()) {
    if (e.value("event", "") != "plant") continue;
    if (e["data"]["kind"] == "chain_contradicted") {
      ++contradicted;
      EXPECT_NE(e["data"]["message"].get<std::string>().find("model.chain.current_sensor.offset"), std::string::npos)
          << e.dump();
    }
    if (e["data"]["kind"] == "chain_agrees") ADD_FAILURE() << e.dump();
  }
  EXPECT_EQ(contradicted, 1);
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  EXPECT_NE(daemon.process.err().find("contradicts"), std::string::npos) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 5u);
  EXPECT_TRUE(h.front()["chain_contradiction"].is_null()) << h.front().dump();  // one capture: not known yet
  EXPECT_TRUE(h.back()["chain_contradiction"].is_string()) << h.back().dump();
}

TEST(ClosedReading, TheConsistencyVerdictIsAVerdictOfItsOwnInStatusAndRecords) {
  // adequacy.consistency off (the default): status `theta_inconsistent` null, the records' field null. On: compared
  // from the first operation with a trusted reading model, an object in status, a boolean in every record; on
  // this in-class plant it is not raised, and the J monitor's warm-up of 3 is over.
  {
    TempDir d;
    const std::vector<json> h = operate_sim(d, sim_config(d), 3);
    ASSERT_EQ(h.size(), 3u);
    for (const json& r : h)
      EXPECT_TRUE(r.contains("theta_inconsistent") && r["theta_inconsistent"].is_null()) << r.dump();
  }
  TempDir d;
  Daemon daemon{d, sim_config(d, {{"mapping: stops ", "adequacy: {consistency: true, warmup: 3, window: 3}\nmapping: stops "}})};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(c.call("operate", {{"n", 8}}, 120).contains("result"));
  const json st = c.result("status");
  ASSERT_TRUE(st["theta_inconsistent"].is_object()) << st.dump();
  const json& ti = st["theta_inconsistent"];
  EXPECT_EQ(ti["active"], false) << ti.dump();
  EXPECT_EQ(ti["compared"], true) << ti.dump();
  EXPECT_TRUE(ti["since"].is_null()) << ti.dump();
  EXPECT_LT(number_of(ti["excess"]), 1.0) << ti.dump();
  EXPECT_TRUE(ti["deviation"]["5"].is_number()) << ti.dump();
  EXPECT_TRUE(ti["deviation"]["10"].is_null()) << ti.dump();  // θ10 is not adapted under §3's model
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 8u);
  for (const json& r : h) EXPECT_EQ(r["theta_inconsistent"], false) << r.dump();
}
