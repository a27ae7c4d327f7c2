// The adaptation's deadline (docs/daemon.md, "Deadline") when the strategy is fast enough: the asynchronous
// turns (tell, best, save_state, ask on their own thread) change nothing of §7's law, one evaluation per
// operation. The daemon's records of Nelder–Mead on the simulated relay equal, bit for bit, the operations of
// the synchronous loop that the Monte Carlo runs (OperationCycle::plan → plant → observe, in one thread).
// The budget is long here so that "in time" holds on any machine; what happens when a strategy is late is
// tested with a strategy held at a known point (plugin_fault_test.cpp).
#include <cmath>

#include "daemon_test_support.hpp"
#include "r2r/adapt/cost.hpp"
#include "r2r/config/config.hpp"
#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/plant/simulated_relay.hpp"
#include "strategy_factory.hpp"

using namespace r2r::daemon_test;

namespace {

constexpr int kOperations = 80;

// θ̂ as the record writes it: every component (null for NaN, never here).
std::vector<double> theta_of(const json& r) {
  std::vector<double> t;
  for (const auto& v : r["theta"]) t.push_back(v.get<double>());
  return t;
}

}  // namespace

TEST(Deadline, AFastStrategysRecordsAreThoseOfTheSynchronousLaw) {
  TempDir d;
  const std::string config = config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml",
                                         {kPatient, {"trigger: periodic", "trigger: continuous"},
                                          {"fsync: true ", "fsync: false"}});
  Daemon daemon{d, config};
  daemon.start({"--operations", std::to_string(kOperations)});
  ASSERT_EQ(daemon.process.wait(60), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), static_cast<std::size_t>(kOperations));
  ASSERT_TRUE(contiguous(h));

  // The synchronous law on the same device, strategy and R̂ chain, in this process.
  ::setenv("R2R_PLUGIN_PATH", (std::string(R2R_BINARY_DIR) + "/lib/r2r/plugins").c_str(), 1);
  const r2r::ConfigLoad load = r2r::load_config_file(config);
  ASSERT_TRUE(load.ok()) << load.message();
  const r2r::Config& cfg = load.config;
  r2r::daemon::MadeStrategy made = r2r::daemon::make_strategy(cfg, cfg.strategy);
  ASSERT_TRUE(made.ok()) << made.error;
  r2r::StrategyInstance& strategy = *made.instance;
  r2r::SimulatedRelay relay(cfg.device.resolve(), cfg.timeline, cfg.pull_in, cfg.plant);
  r2r::OperationCycle cycle(cfg.timeline, cfg.supply);
  r2r::PlannedOperation planned;
  planned.profile.resize(cfg.timeline.samples());
  r2r::Capture capture;
  capture.i.resize(static_cast<std::size_t>(cfg.timeline.samples()));
  double R_hat = relay.power_up_resistance();
  int fallbacks = 0;
  for (int k = 1; k <= kOperations; ++k) {
    const json& r = h[static_cast<std::size_t>(k - 1)];
    ASSERT_TRUE(cycle.plan(strategy, R_hat, k, &planned).ok());
    ASSERT_TRUE(relay.execute(planned.profile.u, k, &capture).ok);
    const r2r::ClosedDetection closed = r2r::read_closed(planned, capture, cfg.timeline.f_s);
    ASSERT_TRUE(cycle.observe(strategy, planned, capture, closed).ok());
    fallbacks += planned.fallback ? 1 : 0;
    EXPECT_EQ(r["kind"], "planned") << r.dump();
    EXPECT_TRUE(r["told"].get<bool>()) << r.dump();
    EXPECT_FALSE(r["answer_late"].get<bool>()) << r.dump();
    EXPECT_EQ(r["fallback"].get<bool>(), planned.fallback) << r.dump();
    const std::vector<double> theta = theta_of(r);
    ASSERT_EQ(theta.size(), static_cast<std::size_t>(r2r::Theta::kSize));
    for (int j = 1; j <= r2r::Theta::kSize; ++j)
      EXPECT_EQ(theta[static_cast<std::size_t>(j - 1)], planned.used(j)) << "operation " << k << ", θ" << j;
    EXPECT_EQ(r["J"].get<double>(),
              r2r::cost_im(capture.i.data(), planned.profile.y2_hat.data(), capture.i.size(), cfg.timeline.f_s))
        << "operation " << k;
    if (std::isfinite(capture.R_hat) && capture.R_hat > 0.0) R_hat = capture.R_hat;
  }
  // Every turn answered in time, so its pieces are in the record and add up to capture → its plan (compute_us:
  // with this budget the plan always comes before the best θ̂'s fallback); its save_state came after the
  // answer, and the record waited for it (it carries the state saved after that tell).
  for (const json& r : h) {
    ASSERT_TRUE(r["turn_us"].is_object()) << r.dump();
    double sum = 0.0;
    for (const char* piece : {"begin", "wake", "tell", "best", "ask", "seen", "plan"}) {
      ASSERT_TRUE(r["turn_us"][piece].is_number()) << piece << ": " << r.dump();
      EXPECT_GE(r["turn_us"][piece].get<double>(), 0.0) << piece << ": " << r.dump();
      sum += r["turn_us"][piece].get<double>();
    }
    EXPECT_NEAR(sum, r["compute_us"].get<double>(), 0.01) << r.dump();  // µs; the pieces are whole ns
    ASSERT_TRUE(r["turn_us"]["save"].is_number()) << r.dump();
    EXPECT_GE(r["turn_us"]["save"].get<double>(), 0.0) << r.dump();
    // The hand-over: when the capture found the worker asleep, its wake-up is a part of it (same clock).
    ASSERT_TRUE(r["received_us"].is_number()) << r.dump();
    EXPECT_GE(r["received_us"].get<double>(), 0.0) << r.dump();
    if (!r["woke_us"].is_null()) {
      EXPECT_GE(r["woke_us"].get<double>(), 0.0) << r.dump();
      EXPECT_LE(r["woke_us"].get<double>(), r["received_us"].get<double>()) << r.dump();
    }
  }
  // Nelder–Mead did move (a law that played θ_nom throughout would pass the comparison trivially).
  EXPECT_NE(theta_of(h.back()), theta_of(h.front()));
  RecordProperty("fallbacks", fallbacks);
}

TEST(Deadline, AProfileAskedForEarlyWaitsForTheStrategyWithinTheBudget) {
  // A driver that asks for the next profile before the previous capture is even acknowledged (pipeline 2)
  // asks long before the worker has the next ask: the request is held until the strategy's answer (or the
  // budget) instead of being served the best θ̂ at once. With a budget no working strategy misses, every
  // operation plays the strategy's ask.
  TempDir d;
  const std::string config = config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml",
                                         {kPatient, {"fsync: true ", "fsync: false"}});
  Daemon daemon{d, config};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const Finished drv = run({exe("r2r-fake-driver"), "--socket", daemon.driver().string(), "--config", config,
                            "--operations", "60", "--pipeline", "2"},
                           d.path(), 60);
  ASSERT_EQ(drv.code, 0) << drv.err;
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  const json st = c.result("status");
  EXPECT_EQ(st["counters"]["late"], 0) << st["counters"].dump();
  EXPECT_EQ(st["adaptation"]["late_answers"], 0) << st["adaptation"].dump();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const auto h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 60u);
  EXPECT_TRUE(contiguous(h));
  for (const auto& r : h) {
    EXPECT_EQ(r["kind"], "planned") << r.dump();
    EXPECT_TRUE(r["told"].get<bool>()) << r.dump();
    EXPECT_TRUE(r["compute_us"].is_number()) << r.dump();
  }
}
