// The `ceres` strategy's per-operation refit in closed loop (plugins/ceres/README.md, "The refit"): once the fit
// explains the data the next operations keep it without a solve and still track to the floor; the iteration
// budget bounds every tell, and the fit it cuts goes on at the next operation to the accuracy of the unbudgeted
// fit, restorable in its middle; a time limit per turn keeps the best θ̂ known and says so in the saved state
// (fit_status, time_limited); bad data never put NaN in an ask; bad options are refused naming the option.
// Counted in fits, iterations and states, never in seconds.
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>

#include "../../plugins/common/state_codec.hpp"  // Fnv1a: to re-sign an edited state
#include "../strategies/device_loop.hpp"
#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

// The integer of `key` in the strategy's saved state; -1 when absent.
std::int64_t state_integer(StrategyInstance& s, const std::string& key) {
  std::string bytes;
  EXPECT_TRUE(s.save_state(&bytes).ok());
  std::istringstream in(bytes);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(key + " ", 0) == 0) return std::stoll(line.substr(key.size() + 1));
  return -1;
}

Config extended(std::uint64_t device, const std::string& options = "") {
  Config c = test::device_config(device, Mapping::stops, "ceres", options);
  c.model.eddy = true;
  return c;
}

TEST(CeresRefit, AnIdentifiedDeviceIsKeptWithoutASolveAndStillTracks) {
  for (std::uint64_t d : {0, 4}) {
    const Config c = extended(d);
    std::unique_ptr<DeviceRun> run = test::device_run(c, test::make_strategy(c));
    int fitted = 0, kept = 0, under_way = 0;
    double worst_late = 0.0;
    for (int k = 1; k <= 30; ++k) {
      OperationRecord rec;
      ASSERT_TRUE(run->step(&rec).ok());
      const std::int64_t status = state_integer(run->strategy(), "fit_status");
      fitted += status == 1 ? 1 : 0;
      kept += status == 2 ? 1 : 0;
      under_way += status == 5 ? 1 : 0;  // the iteration budget ended the tell, the fit goes on
      if (k > 20) worst_late = std::max(worst_late, test::ranked(rec.metrics.nrmse_z));
    }
    std::printf("device %llu: %d of 30 operations refitted, %d kept, %d with the fit under way; worst NRMSE_z "
                "of 21..30 %.2e\n",
                static_cast<unsigned long long>(d), fitted, kept, under_way, worst_late);
    EXPECT_GE(kept, 20) << "device " << d;
    EXPECT_EQ(fitted + kept + under_way, 30) << "device " << d;
    EXPECT_LE(worst_late, 1e-4) << "device " << d;
    EXPECT_EQ(state_integer(run->strategy(), "time_limited"), 0);
    EXPECT_EQ(state_integer(run->strategy(), "failed_fits"), 0);
  }
}

TEST(CeresRefit, ATimeLimitKeepsTheBestThetaAndSaysSo) {
  // A limit no fit can meet: every turn stops before its first solve and keeps its start (θ_nom in θ1..θ9, the
  // warm start x = 1 in θ10: the best θ̂ the fit knows), with fit_status 3 (time_limit) and the count in the
  // saved state; no ask is ever non-finite.
  const Config c = extended(0, "time_limit: 1.0e-9\n");
  std::unique_ptr<DeviceRun> run = test::device_run(c, test::make_strategy(c));
  const Theta nominal = run->strategy().problem().theta_nominal;
  for (int k = 1; k <= 3; ++k) {
    OperationRecord rec;
    ASSERT_TRUE(run->step(&rec).ok());
    EXPECT_EQ(state_integer(run->strategy(), "fit_status"), 3) << "operation " << k;
    Theta ask;
    ASSERT_TRUE(run->strategy().ask(&ask).ok());
    for (int j = 1; j <= Theta::kSize; ++j) {
      EXPECT_TRUE(std::isfinite(ask(j))) << "theta" << j;
      if (j != 7 && j != Theta::kEddy) {
        EXPECT_EQ(ask(j), nominal(j)) << "theta" << j << ", operation " << k;
      }
    }
  }
  EXPECT_EQ(state_integer(run->strategy(), "time_limited"), 3);
  // A limit a fit can meet changes nothing it asks: the strategy is the same as without one.
  const Config generous = extended(0, "time_limit: 1000\n");
  const std::vector<OperationRecord> a = test::run_device(generous, 3), b = test::run_device(extended(0), 3);
  for (std::size_t k = 0; k < a.size(); ++k)
    for (int j = 1; j <= Theta::kSize; ++j) EXPECT_EQ(a[k].theta_used(j), b[k].theta_used(j)) << "theta" << j;
}

TEST(CeresRefit, TheIterationBudgetBoundsEveryTell) {
  // Each tell's fits spend at most iterations_per_operation iterations (turn_iterations of the saved state), from
  // θ_nom, through the continuation, the restarts and the refits after it; without a budget device 0 spends 79 in
  // its first tell, so the bound is what holds them. Device 147 restarts its fit (~800 iterations in its first two
  // tells without a budget); the eddy plant is fitted with θ10.
  struct Case {
    std::uint64_t device;
    double epsilon;
  };
  for (const Case& c : {Case{0, 0.0}, Case{147, 0.0}, Case{2, 0.05}}) {
    for (int budget : {0, 6, 20}) {
      if (budget == 0 && c.device != 0) continue;
      Config config = extended(c.device, "iterations_per_operation: " + std::to_string(budget) + "\n");
      config.plant.effects.dynamics.eddy_epsilon = c.epsilon;
      std::unique_ptr<DeviceRun> run = test::device_run(config, test::make_strategy(config));
      std::int64_t most = 0, under_way = 0;
      for (int k = 1; k <= 8; ++k) {
        OperationRecord rec;
        ASSERT_TRUE(run->step(&rec).ok());
        const std::int64_t spent = state_integer(run->strategy(), "turn_iterations");
        most = std::max(most, spent);
        under_way += state_integer(run->strategy(), "fit_status") == 5 ? 1 : 0;
        if (budget > 0) {
          EXPECT_LE(spent, budget) << "device " << c.device << ", operation " << k;
        }
      }
      std::printf("device %llu, epsilon %.2f, budget %d: at most %lld iterations in a tell, %lld tells with the "
                  "fit under way\n",
                  static_cast<unsigned long long>(c.device), c.epsilon, budget, static_cast<long long>(most),
                  static_cast<long long>(under_way));
      if (budget == 0) {
        EXPECT_GT(most, 20) << "device " << c.device;  // the fit from θ_nom alone is ~100 iterations
        EXPECT_EQ(under_way, 0);
      } else {
        EXPECT_GT(under_way, 0) << "device " << c.device;
        EXPECT_EQ(state_integer(run->strategy(), "budget_limited"), under_way);
      }
    }
  }
}

TEST(CeresRefit, AFitTheBudgetCutsReachesTheAccuracyOfTheWholeFit) {
  // Resumed at every operation on that operation's data, the budgeted fit ends where the fit without a budget
  // ends: NRMSE_z at K = 30 at the numerical floor (≤ 1e-4, the goal in class) and within 10 % of the
  // unbudgeted run's, on seed-1 devices (and the eddy plant ε = 0.05). (Not on every device: one whose fit needs
  // the restarts, such as 147 with ~1000 iterations over its first operations, takes that many iterations at 20
  // a tell; plugins/ceres/README.md.)
  struct Case {
    std::uint64_t device;
    double epsilon;
  };
  for (const Case& c : {Case{0, 0.0}, Case{3, 0.0}, Case{2, 0.05}}) {
    double at_30[2] = {0.0, 0.0};
    for (int budget : {0, 20}) {
      Config config = extended(c.device, "iterations_per_operation: " + std::to_string(budget) + "\n");
      config.plant.effects.dynamics.eddy_epsilon = c.epsilon;
      const std::vector<OperationRecord> records = test::run_device(config, 30);
      at_30[budget == 0 ? 0 : 1] = test::ranked(records.back().metrics.nrmse_z);
    }
    std::printf("device %llu, epsilon %.2f: NRMSE_z at 30 without a budget %.3e, with 20 a tell %.3e\n",
                static_cast<unsigned long long>(c.device), c.epsilon, at_30[0], at_30[1]);
    EXPECT_LE(at_30[1], 1e-4) << "device " << c.device;
    EXPECT_LE(at_30[1], 1.1 * at_30[0]) << "device " << c.device;
  }
}

// Runs `before` operations of c's strategy on its device, restores a copy from the saved state and checks that
// both ask bitwise the same for `after` more operations told the same data; returns the fit_status at the save.
std::int64_t restored_run_matches(const Config& c, int before, int after) {
  SimulatedRelay plant(c.device.resolve(), c.timeline, c.pull_in, c.plant);
  OperationCycle cycle_a(c.timeline, c.supply), cycle_b(c.timeline, c.supply);
  StrategyInstance original = test::make_strategy(c);
  PlannedOperation planned_a, planned_b;
  planned_a.profile.resize(c.timeline.samples());
  planned_b.profile.resize(c.timeline.samples());
  Capture capture;
  double R_hat = plant.power_up_resistance();
  std::int64_t op = 0;
  for (int k = 0; k < before; ++k) {
    ++op;
    EXPECT_TRUE(cycle_a.plan(original, R_hat, op, &planned_a).ok());
    EXPECT_TRUE(plant.execute(planned_a.profile.u, op, &capture).ok);
    if (std::isfinite(capture.R_hat)) R_hat = capture.R_hat;
    EXPECT_TRUE(cycle_a.observe(original, planned_a, capture, read_closed(planned_a, capture, c.timeline.f_s)).ok());
  }
  const std::int64_t status = state_integer(original, "fit_status");
  std::string state;
  EXPECT_TRUE(original.save_state(&state).ok());
  StrategyInstance copy = test::make_strategy(c);
  const StrategyStatus loaded = copy.load_state(state);
  EXPECT_TRUE(loaded.ok()) << loaded.message;
  cycle_b.set_last_used(cycle_a.last_used());
  for (int k = 0; k < after; ++k) {
    ++op;
    EXPECT_TRUE(cycle_a.plan(original, R_hat, op, &planned_a).ok());
    EXPECT_TRUE(cycle_b.plan(copy, R_hat, op, &planned_b).ok());
    EXPECT_EQ(std::memcmp(planned_a.asked.v.data(), planned_b.asked.v.data(), sizeof planned_a.asked.v), 0)
        << "operation " << op << " after a restore at " << before;
    EXPECT_TRUE(plant.execute(planned_a.profile.u, op, &capture).ok);
    if (std::isfinite(capture.R_hat)) R_hat = capture.R_hat;
    const ClosedDetection closed = read_closed(planned_a, capture, c.timeline.f_s);
    EXPECT_TRUE(cycle_a.observe(original, planned_a, capture, closed).ok());
    EXPECT_TRUE(cycle_b.observe(copy, planned_b, capture, closed).ok());
  }
  std::string a, b;
  EXPECT_TRUE(original.save_state(&a).ok());
  EXPECT_TRUE(copy.save_state(&b).ok());
  EXPECT_EQ(a, b);
  return status;
}

TEST(CeresRefit, ARunRestoredInTheMiddleOfAFitAsksWhatTheOriginalAsks) {
  // With 6 iterations a tell the fit from θ_nom is under way for several operations: saved in the middle of its
  // continuation (and of the restarts, device 147), the restored copy goes on with it exactly as the original.
  EXPECT_EQ(restored_run_matches(extended(0, "iterations_per_operation: 6\n"), 1, 5), 5);
  EXPECT_EQ(restored_run_matches(extended(0, "iterations_per_operation: 6\n"), 3, 4), 5);
  EXPECT_EQ(restored_run_matches(extended(147, "iterations_per_operation: 6\n"), 4, 4), 5);
}

TEST(CeresRefit, AStateWhoseFitUnderWayIsInconsistentIsRefused) {
  // A fit under way (job 1) without its suspended solve is no state a strategy writes: refused, naming it.
  const Config c = extended(0, "iterations_per_operation: 6\n");
  std::unique_ptr<DeviceRun> run = test::device_run(c, test::make_strategy(c));
  OperationRecord rec;
  ASSERT_TRUE(run->step(&rec).ok());
  ASSERT_EQ(state_integer(run->strategy(), "job"), 1);
  std::string state;
  ASSERT_TRUE(run->strategy().save_state(&state).ok());
  StrategyInstance good = test::make_strategy(c);
  ASSERT_TRUE(good.load_state(state).ok());
  std::string bad = state.substr(0, state.rfind("checksum "));
  const std::size_t at = bad.find("\nrunning 1\n");
  ASSERT_NE(at, std::string::npos);
  bad.replace(at, 11, "\nrunning 0\n");
  bad += "checksum " + plugins::hex64(plugins::Fnv1a().bytes(bad.data(), bad.size()).value()) + "\n";
  StrategyInstance restored = test::make_strategy(c);
  const StrategyStatus loaded = restored.load_state(bad);
  EXPECT_FALSE(loaded.ok());
  std::printf("refused: %s\n", loaded.message.c_str());
  EXPECT_TRUE(loaded.message.find("progress_x") != std::string::npos ||
              loaded.message.find("fit under way") != std::string::npos)
      << loaded.message;
}

TEST(CeresRefit, NaNSamplesAndADivergingFitNeverPutNaNInAnAsk) {
  // Device 0 with a fit under way (4 iterations a tell): operation 2 tells NaN samples, operations 3..6 a current
  // no relay draws (its sign flipped: every fit lands on the bounds, far from explaining it); every ask is finite
  // and the strategy keeps asking (the safeguard takes over while the model does not explain the data).
  const Config c = extended(0, "iterations_per_operation: 4\n");
  SimulatedRelay plant(c.device.resolve(), c.timeline, c.pull_in, c.plant);
  OperationCycle cycle(c.timeline, c.supply);
  StrategyInstance s = test::make_strategy(c);
  PlannedOperation planned;
  planned.profile.resize(c.timeline.samples());
  Capture capture;
  double R_hat = plant.power_up_resistance();
  for (std::int64_t op = 1; op <= 10; ++op) {
    ASSERT_TRUE(cycle.plan(s, R_hat, op, &planned).ok());
    for (int j = 1; j <= Theta::kSize; ++j) {
      ASSERT_TRUE(std::isfinite(planned.asked(j))) << "theta" << j << ", operation " << op;
    }
    ASSERT_TRUE(plant.execute(planned.profile.u, op, &capture).ok);
    if (std::isfinite(capture.R_hat)) R_hat = capture.R_hat;
    if (op == 2)
      for (std::size_t k = 0; k < capture.i.size(); k += 7) capture.i[k] = std::numeric_limits<double>::quiet_NaN();
    if (op >= 3 && op <= 6)
      for (double& i : capture.i) i = -i;
    const StrategyStatus told = cycle.observe(s, planned, capture, read_closed(planned, capture, c.timeline.f_s));
    ASSERT_TRUE(told.ok()) << told.message;
    EXPECT_LE(state_integer(s, "turn_iterations"), 4) << "operation " << op;
  }
  Theta best;
  double cost = 0.0;
  ASSERT_TRUE(s.best(&best, &cost).ok());
  for (int j = 1; j <= Theta::kSize; ++j) EXPECT_TRUE(std::isfinite(best(j))) << "theta" << j;
}

TEST(CeresRefit, BadRefitOptionsAreRefusedNamingTheOption) {
  for (const char* bad : {"jacobian: forward\n", "refit_above: 0.5\n", "refit_above: .nan\n", "time_limit: -1\n",
                          "time_limit: .inf\n", "iterations_per_operation: 1\n", "iterations_per_operation: -5\n",
                          "iterations_per_operation: 2.5\n"}) {
    const std::string options = bad;
    const std::string key = options.substr(0, options.find(':'));
    try {
      test::make_strategy(extended(0, options));
      ADD_FAILURE() << "accepted " << options;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(test::make_strategy(extended(0, "{jacobian: central, refit_above: 0, time_limit: 0.05}")));
  EXPECT_NO_THROW(test::make_strategy(extended(0, "iterations_per_operation: 0\n")));
}

}  // namespace
}  // namespace r2r
