// r2rd and r2r-fake-driver as separate processes over the driver socket, on the non-nominal device of the
// shipped configs: R2R-IM learns (J falls by more than 10x in 200 operations), R2R-DM by a config switch (v_c
// falls by more than 50x), and r2rctl answers. Also the README's command on the built-in simulator.
#include <cmath>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

struct Outcome {
  std::vector<json> history;
  json status, params;
};

Outcome run_over_socket(TempDir& d, const std::string& config, int operations) {
  Outcome o;
  Daemon daemon{d, config};
  daemon.start({"--plant", "socket"});
  EXPECT_TRUE(daemon.ready()) << daemon.process.err();
  const Finished drv = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", config,
                       "--operations", std::to_string(operations)},
                      d.path(), 60);
  EXPECT_EQ(drv.code, 0) << drv.err;
  Control c;
  EXPECT_TRUE(c.connect(daemon.control()));
  o.status = c.result("status");
  o.params = c.result("params");
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  o.history = history_on_disk(daemon.state());
  return o;
}

std::vector<double> column(const std::vector<json>& h, const char* key, std::size_t from) {
  std::vector<double> v;
  for (std::size_t k = from; k < h.size(); ++k) v.push_back(h[k][key].is_number() ? h[k][key].get<double>() : INFINITY);
  return v;
}

}  // namespace

TEST(EndToEnd, ImLearnsOverTheDriverSocket) {
  TempDir d;
  const Outcome o = run_over_socket(d, config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", {kPatient}), 200);
  ASSERT_EQ(o.history.size(), 200u);
  EXPECT_TRUE(contiguous(o.history));
  const double J1 = o.history[0]["J"].get<double>();
  const double last20 = median(column(o.history, "J", 180));
  EXPECT_LE(last20, 0.1 * J1) << "J1 " << J1 << ", median J of 181..200 " << last20;
  EXPECT_EQ(o.status["operations"]["durable"], 200);
  EXPECT_EQ(o.status["strategy"]["id"], "nelder_mead");
  EXPECT_EQ(o.status["plant"]["kind"], "socket");
  EXPECT_EQ(o.status["plant"]["errors"], 0);
  EXPECT_EQ(o.status["plant"]["allocations"], 0) << "the plant thread allocated on its path";
  EXPECT_EQ(o.status["counters"]["late"], 0);
  // Every operation was the strategy's ask, told (the driver waits for each ack: the next profile is ready).
  for (const auto& r : o.history) EXPECT_TRUE(r["told"].get<bool>()) << r.dump();
  EXPECT_EQ(o.params["adapted"].size(), 8u);  // stops: θ1..θ6, θ8, θ9
}

TEST(EndToEnd, DmByConfigSwitch) {
  TempDir d;
  const Outcome o =
      run_over_socket(d, config_from(source("configs/r2rd-dm.yaml"), d / "r2rd-dm.yaml", {kPatient}), 200);
  ASSERT_EQ(o.history.size(), 200u);
  EXPECT_TRUE(contiguous(o.history));
  EXPECT_EQ(o.status["strategy"]["id"], "r2r_dm");
  EXPECT_EQ(o.history.back()["strategy"], "r2r_dm");
  EXPECT_EQ(o.status["counters"]["late"], 0) << "every operation was the strategy's own ask";
  const double v1 = o.history[0]["v_c"].get<double>();
  const double last20 = median(column(o.history, "v_c", 180));
  // Measured: 0.47 m/s at operation 1, a median of 3.9 mm/s over 181..200 (×0.0083). The bound leaves a
  // factor of 2.4 for another compiler's rounding, and fails for a strategy that merely halves the speed.
  EXPECT_LE(last20, 0.02 * v1) << "v_c of operation 1 " << v1 << ", median of the last 20 " << last20;
}

TEST(EndToEnd, R2rctlAnswers) {
  TempDir d;
  Daemon daemon{d, source("configs/r2rd.yaml").string()};
  daemon.start({"--trigger", "manual"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const std::string sock = daemon.control().string();
  const Finished op = run({exe("r2rctl"), "--socket", sock, "operate", "-n", "5"}, d.path());
  ASSERT_EQ(op.code, 0) << op.err;
  EXPECT_NE(op.out.find("planned"), std::string::npos) << op.out;
  for (const char* m : {"status", "params", "history"}) {
    const Finished j = run({exe("r2rctl"), "--socket", sock, "--json", m}, d.path());
    ASSERT_EQ(j.code, 0) << m << ": " << j.err;
    const json parsed = json::parse(j.out, nullptr, false);
    ASSERT_FALSE(parsed.is_discarded()) << j.out;
    const Finished t = run({exe("r2rctl"), "--socket", sock, m}, d.path());
    ASSERT_EQ(t.code, 0) << t.err;
    EXPECT_FALSE(t.out.empty());
    if (std::string(m) == "status") {
      EXPECT_EQ(parsed["operations"]["durable"], 5);
      EXPECT_NE(t.out.find("durable"), std::string::npos) << t.out;
      EXPECT_EQ(parsed["model_inadequate"]["active"], false);  // five operations: still warming up
      EXPECT_NE(t.out.find("model adequacy"), std::string::npos) << t.out;
    }
    if (std::string(m) == "params") {
      EXPECT_EQ(parsed["theta"].size(), 10u);  // θ1..θ10
      EXPECT_NE(t.out.find("theta9"), std::string::npos) << t.out;
      // θ10 is not part of this model (no model.eddy): the table leaves its row out.
      EXPECT_EQ(t.out.find("theta10"), std::string::npos) << t.out;
    }
    if (std::string(m) == "history") {
      EXPECT_EQ(parsed["operations"].size(), 5u);
    }
  }
  // Errors come back with their stable name and exit code 1; no daemon is exit code 3.
  const Finished bad = run({exe("r2rctl"), "--socket", sock, "strategy", "select", "no_such_strategy"}, d.path());
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("PluginError"), std::string::npos) << bad.err;
  const Finished none = run({exe("r2rctl"), "--socket", (d / "nothing.sock").string(), "status"}, d.path());
  EXPECT_EQ(none.code, 3) << none.err;
  // watch: the next operation arrives as an event.
  Process watch;
  watch.start({exe("r2rctl"), "--socket", sock, "--json", "watch", "--events", "operation", "--count", "2"},
              d / "watch.out", d / "watch.err");
  ASSERT_TRUE(wait_until([&] { return watch.out().find("subscribed") != std::string::npos; }, 5)) << watch.err();
  ASSERT_EQ(run({exe("r2rctl"), "--socket", sock, "operate", "-n", "2"}, d.path()).code, 0);
  EXPECT_EQ(watch.wait(10), 0) << watch.err();
  EXPECT_NE(watch.out().find("\"k\":7"), std::string::npos) << watch.out();
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0);
}

TEST(EndToEnd, ReadmeCommandOnTheSimulator) {
  // The README's command (with a scratch state directory and socket, and a faster rate to keep the test short).
  TempDir d;
  const Finished r = run({exe("r2rd"), "--config", source("configs/r2rd.yaml").string(), "--state-dir",
                     (d / "state").string(), "--socket", (d / "r2rd.sock").string(), "--operations", "30", "--rate",
                     "200", "--foreground"},
                    d.path(), 60);
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream lines(r.out);
  std::string header, line;
  std::getline(lines, header);
  EXPECT_NE(header.find("NRMSE_z"), std::string::npos) << header;
  int n = 0;
  while (std::getline(lines, line)) {
    std::istringstream f(line);
    std::int64_t k = 0;
    std::string kind, J, v_c, nrmse;
    f >> k >> kind >> J >> v_c >> nrmse;
    ++n;
    EXPECT_EQ(k, n) << line;
    EXPECT_TRUE(std::isfinite(std::stod(J))) << line;
    EXPECT_TRUE(std::isfinite(std::stod(nrmse))) << line;  // the simulator's ground truth
  }
  EXPECT_EQ(n, 30);
}

namespace {

// r2rd with a driver simulating the relay of configs/r2rd.yaml, the adequacy alarm after 20 operations over windows of 10,
// `strategy` and the plant's effects replaced; 40 operations; the status and the log after.
struct AdequacyOutcome {
  json status;
  std::string log;
  std::string status_text;  // r2rctl status
};

AdequacyOutcome adequacy_run(TempDir& d, const std::string& strategy, const std::string& effects,
                             const std::vector<std::string>& driver_args = {}, int operations = 40) {
  const std::string cfg = config_from(
      source("configs/r2rd.yaml"), d / "adequacy.yaml",
      {{"id: nelder_mead", "id: " + strategy},
       {"budget: 0.001", "budget: 600"},  // every operation waits for the strategy: none is late, all are told
       {"\ndaemon:", "\nadequacy: {factor: 10, window: 10, warmup: 20}\nplant:\n  effects: " + effects + "\ndaemon:"}});
  // Over the driver socket (the fake driver waits for each acknowledgement) with a budget no strategy call
  // reaches: every operation is the strategy's ask, told, however slow the machine.
  Daemon daemon{d, cfg};
  daemon.start({"--plant", "socket"});
  AdequacyOutcome o;
  EXPECT_TRUE(daemon.ready()) << daemon.process.err();
  std::vector<std::string> argv{exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", cfg,
                                "--operations", std::to_string(operations)};
  argv.insert(argv.end(), driver_args.begin(), driver_args.end());
  const Finished drv = run(argv, d.path(), 120);
  EXPECT_EQ(drv.code, 0) << drv.err;
  Control c;
  EXPECT_TRUE(c.connect(daemon.control()));
  o.status = c.result("status");
  o.status_text = run({exe("r2rctl"), "--socket", daemon.control().string(), "status"}, d.path()).out;
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  o.log = daemon.process.out() + daemon.process.err();
  EXPECT_EQ(o.status["counters"]["late"], 0);
  return o;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST(EndToEnd, ModelInadequateIsRaisedOnceOnAPlantBeyondTheModel) {
  // Eddy currents of ε = 0.1 (§11.1) and the model of §3: no θ̂ makes the current match; J stays orders of
  // magnitude above J_noise. The condition is raised once: one journal warning, `status` active with its ratio.
  TempDir d;
  const AdequacyOutcome o = adequacy_run(d, "nelder_mead", "{eddy: {epsilon: 0.1}}");
  ASSERT_TRUE(o.status["model_inadequate"].is_object()) << o.status.dump();
  EXPECT_EQ(o.status["model_inadequate"]["active"], true) << o.status["model_inadequate"].dump();
  EXPECT_GT(o.status["model_inadequate"]["ratio"].get<double>(), 10.0);
  EXPECT_EQ(count(o.log, "model inadequate after operation"), 1u) << o.log;
}

TEST(EndToEnd, AnInClassAlarmOfAStrategyThatHasNotConvergedIsLabelledTheta) {
  // The plant of §2 under Nelder–Mead, which is still far from the noise-free floor after 20 operations
  // (docs/strategies.md): the condition is raised, and its residual is what a change of θ̂ would remove. It was
  // labelled by the regressor it resembled most (offset, flux_rate: an eddy loop this plant does not have).
  TempDir d;
  const AdequacyOutcome o = adequacy_run(d, "nelder_mead", "{}");
  const json& mi = o.status["model_inadequate"];
  ASSERT_TRUE(mi.is_object()) << o.status.dump();
  ASSERT_EQ(mi["active"], true) << mi.dump();
  EXPECT_EQ(mi["structure"], "theta") << mi.dump();
  EXPECT_GT(mi["correlation"].get<double>(), 0.9) << mi.dump();
  EXPECT_EQ(count(o.log, "the residual correlates with theta"), 1u) << o.log;
}

TEST(EndToEnd, ADriverAddingNoiseToItsPrefluxSamplesDoesNotClearTheCondition) {
  // σ is estimated from the driver's pre-flux samples. The eddy plant's condition is raised at operation 31;
  // from operation 40 the driver adds 50 mA of white noise to those samples only (J_noise × ~1e8). Before, the
  // condition cleared ("model adequate again"); now the estimate is bounded by adequacy.sigma_max, a raised
  // condition is judged with σ at its raising, and the noise warning is raised once (status, journal, r2rctl).
  TempDir d;
  const AdequacyOutcome o =
      adequacy_run(d, "nelder_mead", "{eddy: {epsilon: 0.1}}", {"--preflux-noise-from", "40"}, 60);
  const json& mi = o.status["model_inadequate"];
  ASSERT_TRUE(mi.is_object()) << o.status.dump();
  EXPECT_EQ(mi["active"], true) << mi.dump();
  EXPECT_EQ(count(o.log, "model inadequate after operation"), 1u) << o.log;
  EXPECT_EQ(count(o.log, "model adequate again"), 0u) << o.log;
  EXPECT_EQ(mi["sigma_estimated"], true) << mi.dump();
  EXPECT_EQ(mi["sigma_suspect"], true) << mi.dump();
  EXPECT_EQ(mi["sigma_reason"], "above sigma_max") << mi.dump();
  EXPECT_GT(mi["sigma_estimate"].get<double>(), 0.03) << mi.dump();
  EXPECT_LT(mi["sigma"].get<double>(), 1e-3) << mi.dump();  // judged with σ at the raising
  EXPECT_EQ(mi["sigma_max"], 0.01);
  EXPECT_EQ(count(o.log, "noise estimate suspect after operation"), 1u) << o.log;
  EXPECT_NE(o.status_text.find("SUSPECT: above sigma_max"), std::string::npos)
      << o.status_text;
}

TEST(EndToEnd, ModelInadequateStaysQuietInsideTheModelClass) {
  // The plant of §2 under ceres, which reaches the numerical floor within 20 operations (docs/strategies.md):
  // the condition must not be raised.
  // The ThreadSanitizer job builds only the plugins the daemon's own tests need (not ceres, whose library is not
  // instrumented); the plain and AddressSanitizer suites run this test.
  if (!fs::exists(fs::path(R2R_BINARY_DIR) / "lib/r2r/plugins/r2r_strategy_ceres.so"))
    GTEST_SKIP() << "the ceres plugin is not built in this tree";
  TempDir d;
  const AdequacyOutcome o = adequacy_run(d, "ceres", "{}");
  ASSERT_TRUE(o.status["model_inadequate"].is_object()) << o.status.dump();
  EXPECT_EQ(o.status["model_inadequate"]["active"], false) << o.status["model_inadequate"].dump();
  EXPECT_EQ(count(o.log, "model inadequate"), 0u) << o.log;
  EXPECT_EQ(o.status["operations"]["durable"], 40);
}
