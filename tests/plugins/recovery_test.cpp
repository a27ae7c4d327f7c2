// nelder_mead's recovery options (docs/strategies.md, "Recovery"): re-measuring the best vertex, and re-opening
// the search after a change of the device, on constructed costs whose change is at a known operation.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <sstream>
#include <string>

#include "r2r/adapt/strategy_host.hpp"
#include "test_host.hpp"

#ifndef R2R_TEST_PLUGIN_DIR
#error "R2R_TEST_PLUGIN_DIR must name the plugin directory"
#endif

namespace r2r {
namespace {

StrategyCreate make(const std::string& options) {
  const PluginLoad l = find_strategy("nelder_mead", {R2R_TEST_PLUGIN_DIR});
  EXPECT_TRUE(l.ok()) << l.error.message;
  return StrategyInstance::create(*l.plugin, test::make_problem(Mapping::paper, options));
}

// The restart count the saved state records ("restarts N"); -1 when the state has no such line (options off).
std::int64_t restarts_of(StrategyInstance& s) {
  std::string bytes;
  EXPECT_TRUE(s.save_state(&bytes).ok());
  std::istringstream in(bytes);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("restarts ", 0) == 0) return std::stoll(line.substr(9));
  return -1;
}

// Runs operations first..last on J(op, θ̂); returns the restart count after each.
std::vector<std::int64_t> run(StrategyInstance& s, int first, int last,
                              const std::function<double(int, const Theta&)>& J) {
  std::vector<std::int64_t> restarts;
  for (int op = first; op <= last; ++op) {
    Theta t;
    EXPECT_TRUE(s.ask(&t).ok());
    test::SyntheticOperation o(op, t, J(op, t));
    if (!s.problem().in_bounds(t)) o.obs.mark_ask_failed(s.problem().theta_nominal, true, false);
    const StrategyStatus st = s.tell(o.obs);
    EXPECT_TRUE(st.ok()) << st.message;
    restarts.push_back(restarts_of(s));
  }
  return restarts;
}

// A quadratic around x* whose optimum moves by 3 % in x1 at operation `step_at` (a k_s step, say), plus a floor.
struct SteppingCost {
  StrategyProblem problem = test::make_problem();
  int step_at;
  double floor;
  double operator()(int op, const Theta& t) const {
    double J = floor;
    const std::vector<int> a = problem.adapted_or_default();
    for (std::size_t k = 0; k < a.size(); ++k) {
      const double target = 1.0 + 0.02 * static_cast<double>(k % 3) + (op >= step_at && k == 0 ? 0.03 : 0.0);
      const double x = t(a[k]) / problem.theta_nominal(a[k]);
      J += 1e-6 * (x - target) * (x - target);
    }
    return J;
  }
};

TEST(Recovery, OffByDefaultTheStateHasNoRecoveryFields) {
  StrategyCreate c = make("");
  ASSERT_TRUE(c.ok()) << c.error.message;
  EXPECT_EQ(restarts_of(*c.instance), -1);
}

TEST(Recovery, AStepIsDetectedWithinTheRecheckPeriodAndRestartsOnce) {
  StrategyCreate c = make("recheck_every: 20\nrestart_factor: 3\nnoise_sigma: 0\n");
  ASSERT_TRUE(c.ok()) << c.error.message;
  const SteppingCost J{test::make_problem(), 300, 1e-12};
  const std::vector<std::int64_t> r = run(*c.instance, 1, 600, J);
  EXPECT_EQ(r[298], 0) << "a restart before the step";  // after operation 299
  // The first re-measurement after operation 300 sees J jump by ~1e-9 over a recorded ~1e-12: within the period
  // (20), a shrink that defers it (at most n = 6 operations) and the re-measuring operation itself, one restart,
  // and no other through 600.
  int detected = 0;
  for (int op = 300; op <= 600; ++op)
    if (r[static_cast<std::size_t>(op - 1)] == 1 && detected == 0) detected = op;
  ASSERT_GT(detected, 0);
  EXPECT_LE(detected, 300 + 20 + 6 + 1);
  EXPECT_EQ(r.back(), 1);
  // The re-opened search finds the moved optimum: the best J at the end is back near the floor.
  Theta best;
  double cost = 0;
  ASSERT_TRUE(c.instance->best(&best, &cost).ok());
  EXPECT_LT(J(600, best), 1e-10);
}

// The largest |x_j − x_j,centre| over the n + 1 asks after the first restart, x = θ̂/θ_nom, the centre the best
// vertex at the restart: the size of the re-opened simplex.
double reopened_size(const std::string& options) {
  StrategyCreate c = make(options);
  EXPECT_TRUE(c.ok()) << c.error.message;
  if (!c.ok()) return NAN;
  StrategyInstance& s = *c.instance;
  const SteppingCost J{test::make_problem(), 300, 1e-12};
  const std::vector<int> a = s.problem().adapted_or_default();
  Theta centre;
  int after = -1;
  double size = 0.0;
  for (int op = 1; op <= 600 && after < static_cast<int>(a.size()) + 1; ++op) {
    Theta t;
    EXPECT_TRUE(s.ask(&t).ok());
    if (after >= 0) {
      for (int j : a) size = std::max(size, std::abs((t(j) - centre(j)) / s.problem().theta_nominal(j)));
      ++after;
    }
    test::SyntheticOperation o(op, t, J(op, t));
    EXPECT_TRUE(s.tell(o.obs).ok());
    if (after < 0 && restarts_of(s) == 1) {
      double cost = 0;
      EXPECT_TRUE(s.best(&centre, &cost).ok());
      after = 0;
    }
  }
  EXPECT_EQ(after, static_cast<int>(a.size()) + 1) << "no restart in 600 operations";
  return size;
}

TEST(Recovery, TheReopenedSimplexHasRestartStepTimesTheInitialSize) {
  const std::string detector = "recheck_every: 20\nrestart_factor: 3\nnoise_sigma: 0\n";
  const double full = reopened_size(detector);
  const double small = reopened_size(detector + "restart_step: 0.4\n");
  EXPECT_NEAR(full, test::make_problem().initial_step, 1e-12);  // the initial size, x units
  EXPECT_NEAR(small / full, 0.4, 1e-9);
  for (const char* bad : {"restart_step: 0\n", "restart_step: 1.5\n", "restart_step: .nan\n"}) {
    StrategyCreate c = make(detector + bad);
    ASSERT_FALSE(c.ok()) << bad;
    EXPECT_NE(c.error.message.find("restart_step"), std::string::npos) << c.error.message;
  }
}

TEST(Recovery, NoSpuriousRestartOnANoisyUnchangingCost) {
  // J = quadratic + J_noise (1 + 5 % white noise), J_noise of σ = 1 mA over 800 samples at 100 kHz: what an
  // unchanging device under a noisy sensor gives. 600 operations, 20 seeds: never a restart.
  const double J_noise = 1e-6 * 800 / 1e5;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    StrategyCreate c = make("recheck_every: 10\nrestart_factor: 3\nnoise_sigma: 1.0e-3\n");
    ASSERT_TRUE(c.ok()) << c.error.message;
    std::mt19937_64 gen(seed);
    std::normal_distribution<double> n(0.0, 0.05);
    const SteppingCost quad{test::make_problem(), 1 << 30, 0.0};
    const std::vector<std::int64_t> r =
        run(*c.instance, 1, 600, [&](int op, const Theta& t) { return quad(op, t) + J_noise * (1.0 + n(gen)); });
    EXPECT_EQ(r.back(), 0) << "seed " << seed;
  }
}

TEST(Recovery, NaNReMeasurementNeverRestarts) {
  StrategyCreate c = make("recheck_every: 5\nrestart_factor: 3\nnoise_sigma: 0\n");
  ASSERT_TRUE(c.ok()) << c.error.message;
  const SteppingCost J{test::make_problem(), 1 << 30, 1e-12};
  // Every operation from 100 on is NaN (no samples): ranked worst, never a change.
  const std::vector<std::int64_t> r =
      run(*c.instance, 1, 300, [&](int op, const Theta& t) { return op >= 100 ? std::nan("") : J(op, t); });
  EXPECT_EQ(r.back(), 0);
}

TEST(Recovery, ReMeasuringReplacesALuckyLow) {
  // Only re-measurement, no restart: the best vertex's recorded cost is replaced, and the run still converges.
  StrategyCreate c = make("recheck_every: 10\n");
  ASSERT_TRUE(c.ok()) << c.error.message;
  const SteppingCost J{test::make_problem(), 1 << 30, 0.0};
  run(*c.instance, 1, 400, J);
  Theta best;
  double cost = 0;
  ASSERT_TRUE(c.instance->best(&best, &cost).ok());
  EXPECT_LT(cost, 1e-11);
  EXPECT_EQ(restarts_of(*c.instance), 0);
}

TEST(Recovery, ADetectorNeedsANoiseEstimateAndRechecks) {
  StrategyCreate a = make("recheck_every: 10\nrestart_factor: 3\n");
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error.message.find("needs a noise estimate"), std::string::npos) << a.error.message;
  StrategyCreate b = make("restart_factor: 3\nnoise_sigma: 0\n");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error.message.find("needs recheck_every"), std::string::npos) << b.error.message;
  StrategyCreate d = make("recheck_every: 10\nrestart_factor: 3\nnoise_sigma: 1e-3\nestimate_noise: true\n");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error.message.find("conflicts with noise_sigma"), std::string::npos) << d.error.message;
  StrategyCreate e = make("recheck_every: 10\nrestart_factor: 1\nnoise_sigma: 0\n");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error.message.find("restart_factor"), std::string::npos) << e.error.message;
  EXPECT_TRUE(make("recheck_every: 10\nrestart_factor: 3\nestimate_noise: true\n").ok());
}

TEST(Recovery, StateRoundTripsMidCheck) {
  const std::string options = "recheck_every: 7\nrestart_factor: 3\nnoise_sigma: 0\n";
  StrategyCreate c = make(options);
  ASSERT_TRUE(c.ok());
  const SteppingCost J{test::make_problem(), 50, 1e-12};
  run(*c.instance, 1, 64, J);
  std::string bytes;
  ASSERT_TRUE(c.instance->save_state(&bytes).ok());
  StrategyCreate d = make(options);
  ASSERT_TRUE(d.ok());
  ASSERT_TRUE(d.instance->load_state(bytes).ok());
  for (int op = 65; op <= 120; ++op) {
    Theta a, b;
    ASSERT_TRUE(c.instance->ask(&a).ok());
    ASSERT_TRUE(d.instance->ask(&b).ok());
    ASSERT_TRUE(test::bitwise_equal(a, b)) << "operation " << op;
    test::SyntheticOperation oa(op, a, J(op, a)), ob(op, b, J(op, b));
    ASSERT_TRUE(c.instance->tell(oa.obs).ok());
    ASSERT_TRUE(d.instance->tell(ob.obs).ok());
  }
  // A state saved with the options on is foreign to an instance with them off.
  StrategyCreate off = make("");
  ASSERT_TRUE(off.ok());
  EXPECT_FALSE(off.instance->load_state(bytes).ok());
}

}  // namespace
}  // namespace r2r
