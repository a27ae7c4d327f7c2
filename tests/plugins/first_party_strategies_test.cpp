// The rules of the first-party strategies beyond the common conformance: nelder_mead is the online core on
// J_IM, r2r_dm the same on J_DM with its sensor rule, nlopt keeps its asks in bounds and its journal bounded.
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "online_nelder_mead.hpp"
#include "r2r/adapt/cost.hpp"
#include "r2r/adapt/strategy_host.hpp"
#include "test_host.hpp"

#ifndef R2R_TEST_PLUGIN_DIR
#error "R2R_TEST_PLUGIN_DIR must name the plugin directory"
#endif

namespace r2r {
namespace {

using plugins::OnlineNelderMead;
using test::kInf;
using test::kNaN;
using test::SyntheticCost;
using test::SyntheticOperation;

StrategyInstance create(const std::string& id, const StrategyProblem& p) {
  const PluginLoad l = find_strategy(id, {R2R_TEST_PLUGIN_DIR});
  if (!l.ok()) throw std::runtime_error(l.error.message);
  StrategyCreate c = StrategyInstance::create(*l.plugin, p);
  if (!c.ok()) throw std::runtime_error(c.error.message);
  return std::move(*c.instance);
}

PluginError create_error(const std::string& id, const StrategyProblem& p) {
  const PluginLoad l = find_strategy(id, {R2R_TEST_PLUGIN_DIR});
  EXPECT_TRUE(l.ok()) << l.error.message;
  StrategyCreate c = StrategyInstance::create(*l.plugin, p);
  EXPECT_FALSE(c.ok());
  return c.error;
}

Theta ask(StrategyInstance& s) {
  Theta t;
  const StrategyStatus st = s.ask(&t);
  EXPECT_TRUE(st.ok()) << st.message;
  return t;
}

Theta theta_of_x(const StrategyProblem& p, const std::vector<double>& x) {
  Theta t = p.theta_nominal;
  const std::vector<int> a = p.adapted_or_default();
  for (std::size_t k = 0; k < a.size(); ++k) t(a[k]) = p.theta_nominal(a[k]) * x[k];
  return t;
}

// Drives the plugin and the core side by side: `cost(op, data)` is what the plugin computes from the data.
void expect_plugin_is_core(const std::string& id, const std::string& options,
                           double (*cost_from)(const SyntheticOperation&), int operations) {
  const StrategyProblem p = test::make_problem(Mapping::paper, options);
  StrategyInstance s = create(id, p);
  OnlineNelderMead core(std::vector<double>(6, 1.0), 0.05);
  const SyntheticCost J(p);
  for (int op = 1; op <= operations; ++op) {
    const Theta t = ask(s);
    ASSERT_TRUE(test::bitwise_equal(t, theta_of_x(p, core.ask()))) << "operation " << op;
    SyntheticOperation o(op, t, J(t));
    o.obs.v_c_first = 0.5 * J(t) + std::sin(static_cast<double>(op));  // differs from v_c
    double f = cost_from(o);
    if (!p.in_bounds(t)) {
      o.obs.mark_ask_failed(p.theta_nominal, true, false);
      f = kInf;
    }
    ASSERT_TRUE(s.tell(o.obs).ok());
    core.tell(f);
  }
}

double im_cost(const SyntheticOperation& o) { return cost_im(o.i.data(), o.y2_hat.data(), o.i.size(), o.obs.f_s); }
double dm_max(const SyntheticOperation& o) { return cost_dm(o.obs.v_c, o.obs.v_c_first, false); }
double dm_first(const SyntheticOperation& o) { return cost_dm(o.obs.v_c, o.obs.v_c_first, true); }

TEST(NelderMeadPlugin, IsTheOnlineCoreOnJim) { expect_plugin_is_core("nelder_mead", "", &im_cost, 200); }

TEST(NelderMeadPlugin, InitialSimplexIsNominalAndFivePercentSteps) {
  const StrategyProblem p = test::make_problem();
  StrategyInstance s = create("nelder_mead", p);
  const SyntheticCost J(p);
  const std::vector<int> a = p.adapted_or_default();
  ASSERT_EQ(a, (std::vector<int>{1, 2, 3, 4, 5, 6}));
  for (std::size_t k = 0; k <= a.size(); ++k) {
    const Theta t = ask(s);
    for (int j = 1; j <= 9; ++j)
      EXPECT_EQ(t(j), k > 0 && j == a[k - 1] ? p.theta_nominal(j) * 1.05 : p.theta_nominal(j)) << k << " θ" << j;
    SyntheticOperation o(static_cast<std::int64_t>(k + 1), t, J(t));
    ASSERT_TRUE(s.tell(o.obs).ok());
  }
}

TEST(NelderMeadPlugin, OutOfBoundsAskIsInfiniteEvenIfTheHostForgetsToSaySo) {
  StrategyProblem p = test::make_problem();
  p.lower.assign(6, 0.98);
  p.upper.assign(6, 1.02);  // x0 + 0.05 e_1 = 1.05 is outside
  StrategyInstance s = create("nelder_mead", p);
  const SyntheticCost J(p);
  const Theta first = ask(s);
  SyntheticOperation o1(1, first, J(first));
  ASSERT_TRUE(s.tell(o1.obs).ok());
  const Theta second = ask(s);
  ASSERT_FALSE(p.in_bounds(second));
  SyntheticOperation o2(2, second, 0.0);  // unflagged, and a perfect cost in the data
  ASSERT_TRUE(s.tell(o2.obs).ok());
  Theta best;
  double best_cost = 0;
  ASSERT_TRUE(s.best(&best, &best_cost).ok());
  EXPECT_TRUE(test::bitwise_equal(best, first));
  EXPECT_GT(best_cost, 0.0);
}

TEST(R2rDmPlugin, IsTheOnlineCoreOnTheLargestImpactSpeed) { expect_plugin_is_core("r2r_dm", "", &dm_max, 150); }

TEST(R2rDmPlugin, ImpactFirstUsesTheFirstImpactSpeed) {
  expect_plugin_is_core("r2r_dm", "impact: first\n", &dm_first, 150);
}

TEST(R2rDmPlugin, NoImpactSensorIsAClearErrorAndChangesNothing) {
  StrategyInstance s = create("r2r_dm", test::make_problem());
  const Theta t = ask(s);
  SyntheticOperation o(1, t, 1e-3);
  o.obs.impact_measured = false;
  o.obs.v_c = o.obs.v_c_first = kNaN;
  const StrategyStatus st = s.tell(o.obs);
  EXPECT_EQ(st.code, R2R_ERR_UNSUPPORTED);
  EXPECT_NE(st.message.find("r2r_dm needs an impact-velocity measurement; the plant provides none"), std::string::npos)
      << st.message;
  EXPECT_TRUE(test::bitwise_equal(ask(s), t));
  // A forced cost needs no sensor.
  o.obs.forced_cost = kInf;
  o.obs.fallback = true;
  EXPECT_TRUE(s.tell(o.obs).ok());
}

TEST(R2rDmPlugin, NoImpactWithASensorIsInfiniteCostNotAnError) {
  StrategyInstance s = create("r2r_dm", test::make_problem());
  for (int op = 1; op <= 10; ++op) {
    const Theta t = ask(s);
    SyntheticOperation o(op, t, kNaN);  // sensor present, no impact: v_c NaN
    const StrategyStatus st = s.tell(o.obs);
    ASSERT_TRUE(st.ok()) << st.message;
  }
  Theta best;
  double cost = 0;
  ASSERT_TRUE(s.best(&best, &cost).ok());
  EXPECT_EQ(cost, kInf);
}

TEST(R2rDmPlugin, UnknownImpactChoiceIsRejectedListingTheChoices) {
  const PluginError e = create_error("r2r_dm", test::make_problem(Mapping::paper, "impact: last\n"));
  EXPECT_EQ(e.plugin_code, R2R_ERR_INVALID_OPTIONS);
  EXPECT_NE(e.message.find("option 'impact'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("max|first"), std::string::npos) << e.message;
}

// The value of field `key` in a saved state: "key <value>".
std::string field(const std::string& state, const std::string& key) {
  const std::size_t at = state.find("\n" + key + " ");
  if (at == std::string::npos) return "";
  const std::size_t start = at + key.size() + 2;
  return state.substr(start, state.find_first_of(" \n", start) - start);
}

TEST(NloptPlugin, EveryAlgorithmStaysInBoundsAndRoundTrips) {
  for (const char* algorithm : {"LN_SBPLX", "LN_BOBYQA", "LN_COBYLA", "LN_NELDERMEAD"}) {
    SCOPED_TRACE(algorithm);
    StrategyProblem p = test::make_problem(Mapping::paper, std::string("algorithm: ") + algorithm + "\n");
    p.lower.assign(6, 0.9);
    p.upper.assign(6, 1.1);
    StrategyInstance s = create("nlopt", p);
    SyntheticCost J(p);
    J.target[0] = 1.3;  // outside: the bound is active
    const double J0 = J(p.theta_nominal);
    for (int op = 1; op <= 120; ++op) {
      const Theta t = ask(s);
      int violated = 0;
      ASSERT_TRUE(p.in_bounds(t, &violated)) << "θ̂" << violated << " out of bounds at operation " << op;
      SyntheticOperation o(op, t, J(t));
      ASSERT_TRUE(s.tell(o.obs).ok());
      if (op == 61) {
        std::string state;
        ASSERT_TRUE(s.save_state(&state).ok());
        StrategyInstance r = create("nlopt", p);
        ASSERT_TRUE(r.load_state(state).ok());
        EXPECT_TRUE(test::bitwise_equal(ask(r), ask(s)));
      }
    }
    Theta best;
    double cost = 0;
    ASSERT_TRUE(s.best(&best, &cost).ok());
    EXPECT_LT(cost, 0.5 * J0);
    EXPECT_NEAR(best(1) / p.theta_nominal(1), 1.1, 0.02) << "the active bound";
  }
}

TEST(NloptPlugin, JournalIsBoundedAndRestartsBeginAtTheBestPoint) {
  const StrategyProblem p = test::make_problem(Mapping::paper, "restart_every: 10\n");
  StrategyInstance s = create("nlopt", p);
  const SyntheticCost J(p);
  long restarts_seen = 0;
  for (int op = 1; op <= 95; ++op) {
    std::string state;
    ASSERT_TRUE(s.save_state(&state).ok());
    const long restart = std::stol(field(state, "restart"));
    EXPECT_LE(std::stoul(field(state, "journal")), 10u) << "operation " << op;
    const Theta t = ask(s);
    if (restart > restarts_seen) {  // the first ask of a new run is the best point so far
      restarts_seen = restart;
      Theta best;
      double cost = 0;
      ASSERT_TRUE(s.best(&best, &cost).ok());
      EXPECT_TRUE(test::bitwise_equal(t, best)) << "restart " << restart;
    }
    SyntheticOperation o(op, t, J(t));
    ASSERT_TRUE(s.tell(o.obs).ok());
  }
  EXPECT_GE(restarts_seen, 9);
}

TEST(NloptPlugin, ConvergedRunsRestart) {
  // A loose tolerance makes each run converge quickly; the strategy keeps asking (K asks for K operations).
  const StrategyProblem p = test::make_problem(Mapping::paper, "xtol_rel: 0.2\nrestart_every: 1000\n");
  StrategyInstance s = create("nlopt", p);
  const SyntheticCost J(p);
  for (int op = 1; op <= 150; ++op) {
    const Theta t = ask(s);
    SyntheticOperation o(op, t, J(t));
    ASSERT_TRUE(s.tell(o.obs).ok());
  }
  std::string state;
  ASSERT_TRUE(s.save_state(&state).ok());
  EXPECT_GE(std::stol(field(state, "restart")), 1);
}

TEST(NloptPlugin, BadOptionsNameTheOptionAndTheChoices) {
  PluginError e = create_error("nlopt", test::make_problem(Mapping::paper, "algorithm: LN_FOO\n"));
  EXPECT_NE(e.message.find("option 'algorithm'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("LN_SBPLX|LN_BOBYQA|LN_COBYLA|LN_NELDERMEAD"), std::string::npos) << e.message;
  e = create_error("nlopt", test::make_problem(Mapping::paper, "restart_every: 0\n"));
  EXPECT_NE(e.message.find("option 'restart_every'"), std::string::npos) << e.message;
  e = create_error("nlopt", test::make_problem(Mapping::paper, "restart_every: ten\n"));
  EXPECT_NE(e.message.find("must be an integer"), std::string::npos) << e.message;
  e = create_error("nlopt", test::make_problem(Mapping::paper, "tol_x: 1\n"));
  EXPECT_NE(e.message.find("allowed: algorithm, ftol_rel, restart_every, xtol_rel"), std::string::npos) << e.message;
}

TEST(NloptPlugin, StateForOtherOptionsIsForeign) {
  StrategyInstance a = create("nlopt", test::make_problem(Mapping::paper, "restart_every: 50\n"));
  StrategyInstance b = create("nlopt", test::make_problem(Mapping::paper, "restart_every: 60\n"));
  std::string state;
  ASSERT_TRUE(a.save_state(&state).ok());
  const StrategyStatus st = b.load_state(state);
  EXPECT_EQ(st.code, R2R_ERR_INVALID_STATE);
  EXPECT_NE(st.message.find("different problem"), std::string::npos) << st.message;
}

}  // namespace
}  // namespace r2r
