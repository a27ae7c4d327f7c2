// The one conformance suite every strategy plugin passes: parameterised over the plugins found at run time in
// build/lib/r2r/plugins (R2R_TEST_PLUGIN_DIR), so a new plugin is tested by being built.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "r2r/adapt/strategy_host.hpp"
#include "test_host.hpp"

#ifndef R2R_TEST_PLUGIN_DIR
#error "R2R_TEST_PLUGIN_DIR must name the plugin directory"
#endif

namespace r2r {
namespace {

using test::kInf;
using test::kNaN;
using test::SyntheticCost;
using test::SyntheticOperation;

std::vector<StrategyPlugin> discovered() {
  static const std::vector<StrategyPlugin> plugins = scan_strategy_plugins({R2R_TEST_PLUGIN_DIR}).plugins;
  return plugins;
}

TEST(PluginDirectory, HoldsTheFirstPartyPluginsAndNothingBroken) {
  const PluginScan scan = scan_strategy_plugins({R2R_TEST_PLUGIN_DIR});
  for (const PluginError& e : scan.errors) ADD_FAILURE() << to_string(e.kind) << ": " << e.message;
  std::vector<std::string> ids;
  for (const StrategyPlugin& p : scan.plugins) ids.push_back(p.id);
  for (const char* id : {"nelder_mead", "r2r_dm", "nlopt", "ceres", "subspace"})
    EXPECT_NE(std::find(ids.begin(), ids.end(), id), ids.end()) << id << " not found in " R2R_TEST_PLUGIN_DIR;
}

class Conformance : public ::testing::TestWithParam<StrategyPlugin> {
 protected:
  StrategyInstance make(const StrategyProblem& problem) {
    StrategyCreate c = StrategyInstance::create(GetParam(), problem);
    if (!c.ok()) ADD_FAILURE() << c.error.message;
    return std::move(*c.instance);
  }

  // What a runner does with an ask: check it (finite, nominal outside the adapted components).
  static Theta ask(StrategyInstance& s) {
    Theta t;
    const StrategyStatus st = s.ask(&t);
    EXPECT_TRUE(st.ok()) << st.message;
    const StrategyProblem& p = s.problem();
    const std::vector<int> adapted = p.adapted_or_default();
    for (int j = 1; j <= Theta::kSize; ++j) {
      EXPECT_TRUE(std::isfinite(t(j))) << "θ̂" << j;
      if (std::find(adapted.begin(), adapted.end(), j) == adapted.end()) {
        EXPECT_EQ(t(j), p.theta_nominal(j)) << "non-adapted θ̂" << j << " must stay nominal";
      }
    }
    return t;
  }

  // Tells cost J for `asked`, as a runner would: an out-of-bounds ask is not performed; the operation runs at
  // the best point so far and the strategy is told +∞ (§7). Returns whether the ask was in bounds.
  static bool tell(StrategyInstance& s, std::int64_t op, const Theta& asked, double J) {
    SyntheticOperation o(op, asked, J);
    const bool in = s.problem().in_bounds(asked);
    if (!in) {
      Theta best;
      double best_cost = 0;
      EXPECT_TRUE(s.best(&best, &best_cost).ok());
      o.obs.mark_ask_failed(best, /*feasible=*/true, /*in_bounds=*/false);
    }
    const StrategyStatus st = s.tell(o.obs);
    EXPECT_TRUE(st.ok()) << "operation " << op << ": " << st.message;
    return in;
  }

  // Runs `count` operations on cost J; returns the asks.
  static std::vector<Theta> run(StrategyInstance& s, std::int64_t first_op, int count,
                                const std::function<double(const Theta&)>& J) {
    std::vector<Theta> asks;
    for (int k = 0; k < count; ++k) {
      const Theta t = ask(s);
      asks.push_back(t);
      tell(s, first_op + k, t, J(t));
    }
    return asks;
  }
};

TEST_P(Conformance, CreatesAndDestroysRepeatedly) {
  for (int k = 0; k < 20; ++k) {
    StrategyInstance a = make(test::make_problem(Mapping::paper));
    StrategyInstance b = make(test::make_problem(Mapping::stops));
    Theta t;
    EXPECT_TRUE(a.ask(&t).ok());
    EXPECT_TRUE(b.ask(&t).ok());
  }
}

TEST_P(Conformance, FirstAskIsNominalAndAskIsIdempotent) {
  StrategyInstance s = make(test::make_problem());
  const Theta first = ask(s);
  EXPECT_TRUE(test::bitwise_equal(first, s.problem().theta_nominal)) << test::describe(first);  // §7: op 1 at θ_nom
  const Theta again = ask(s);
  EXPECT_TRUE(test::bitwise_equal(first, again));
}

TEST_P(Conformance, BestBeforeAnyTellIsNominalAtInfiniteCost) {
  StrategyInstance s = make(test::make_problem());
  Theta best;
  double cost = 0;
  ASSERT_TRUE(s.best(&best, &cost).ok());
  EXPECT_EQ(cost, kInf);
  EXPECT_TRUE(test::bitwise_equal(best, s.problem().theta_nominal));
}

TEST_P(Conformance, LongLoopStaysFiniteAndReducesTheSyntheticCost) {
  for (Mapping m : {Mapping::paper, Mapping::stops}) {
    StrategyInstance s = make(test::make_problem(m));
    const SyntheticCost J(s.problem());
    const double J0 = J(s.problem().theta_nominal);
    double previous_best = kInf;
    int out_of_bounds = 0;
    for (int op = 1; op <= 300; ++op) {
      const Theta t = ask(s);
      if (!tell(s, op, t, J(t))) ++out_of_bounds;
      Theta best;
      double best_cost = 0;
      ASSERT_TRUE(s.best(&best, &best_cost).ok());
      EXPECT_LE(best_cost, previous_best) << "best cost must never increase (op " << op << ")";
      previous_best = best_cost;
    }
    Theta best;
    double best_cost = 0;
    ASSERT_TRUE(s.best(&best, &best_cost).ok());
    EXPECT_TRUE(s.problem().in_bounds(best));
    EXPECT_NEAR(best_cost, J(best), 1e-9 * J0) << "best() must report the cost told for its point";
    EXPECT_LT(best_cost, 1e-2 * J0) << "300 operations on a quadratic should cut J by 100 (mapping "
                                    << to_string(m) << ", " << out_of_bounds << " asks out of bounds)";
  }
}

TEST_P(Conformance, NanCostsRankWorstAndNeverBecomeBest) {
  StrategyInstance s = make(test::make_problem());
  const SyntheticCost J(s.problem());
  double min_told = kInf;
  for (int op = 1; op <= 90; ++op) {
    const Theta t = ask(s);
    const double cost = op % 3 == 2 ? kNaN : J(t);  // NaN current samples, NaN impact speeds
    if (std::isfinite(cost) && s.problem().in_bounds(t)) min_told = std::min(min_told, cost);
    tell(s, op, t, cost);
  }
  Theta best;
  double best_cost = 0;
  ASSERT_TRUE(s.best(&best, &best_cost).ok());
  EXPECT_TRUE(std::isfinite(best_cost));
  EXPECT_NEAR(best_cost, min_told, 1e-9 * min_told + 1e-300);
}

TEST_P(Conformance, AllNanCostsKeepAskingFinitePoints) {
  StrategyInstance s = make(test::make_problem());
  for (int op = 1; op <= 40; ++op) tell(s, op, ask(s), kNaN);
  Theta best;
  double best_cost = 0;
  ASSERT_TRUE(s.best(&best, &best_cost).ok());
  EXPECT_EQ(best_cost, kInf);
}

TEST_P(Conformance, FailedOperationIsAccepted) {
  StrategyInstance s = make(test::make_problem());
  const SyntheticCost J(s.problem());
  const Theta t = ask(s);
  SyntheticOperation o(1, t, 1.0);  // a large mismatch: the relay never closed
  o.obs.closed_known = true;
  o.obs.closed_in_window = false;
  o.obs.failure = true;
  const StrategyStatus st = s.tell(o.obs);
  EXPECT_TRUE(st.ok()) << st.message;
  run(s, 2, 10, J);
}

TEST_P(Conformance, FallbackDataAreNotCreditedToTheAskedPoint) {
  StrategyInstance s = make(test::make_problem());
  const SyntheticCost J(s.problem());
  const Theta first = ask(s);
  tell(s, 1, first, J(first));
  const Theta second = ask(s);
  // The ask was infeasible: the device ran at `first`; the data say J = 0, which belongs to `first`, and the
  // strategy is told +∞ for `second`. A strategy crediting the data would now report a best cost of 0.
  SyntheticOperation o(2, second, 0.0);
  o.obs.mark_ask_failed(first, /*feasible=*/false, /*in_bounds=*/true);
  const StrategyStatus st = s.tell(o.obs);
  ASSERT_TRUE(st.ok()) << st.message;
  Theta best;
  double best_cost = 0;
  ASSERT_TRUE(s.best(&best, &best_cost).ok());
  EXPECT_NEAR(best_cost, J(first), 1e-12);
  EXPECT_GT(best_cost, 0.0);
  run(s, 3, 10, J);
}

TEST_P(Conformance, TellForAnotherPointIsRejected) {
  StrategyInstance s = make(test::make_problem());
  Theta t = ask(s);
  t(1) *= 1.01;
  SyntheticOperation o(1, t, 1e-3);
  const StrategyStatus st = s.tell(o.obs);
  EXPECT_EQ(st.code, R2R_ERR_PROTOCOL) << st.message;
}

TEST_P(Conformance, SaveLoadGivesBitwiseIdenticalNextAsks) {
  StrategyInstance original = make(test::make_problem(Mapping::stops));
  const SyntheticCost J(original.problem());
  std::int64_t op = 1;
  for (int checkpoint : {0, 1, 2, 5, 13, 40, 120, 250}) {
    while (op <= checkpoint) {
      const Theta t = ask(original);
      tell(original, op++, t, J(t));
    }
    std::string state;
    ASSERT_TRUE(original.save_state(&state).ok());
    StrategyInstance restored = make(original.problem());
    const StrategyStatus st = restored.load_state(state);
    ASSERT_TRUE(st.ok()) << "after " << checkpoint << " operations: " << st.message;
    // Both continue in lockstep on the same costs: every ask must agree bit for bit.
    StrategyInstance& a = original;
    for (int k = 0; k < 12; ++k) {
      const Theta ta = ask(a), tb = ask(restored);
      ASSERT_TRUE(test::bitwise_equal(ta, tb))
          << "after " << checkpoint << "+" << k << " operations:\n" << test::describe(ta) << "\n" << test::describe(tb);
      tell(a, op, ta, J(ta));
      tell(restored, op, tb, J(tb));
      ++op;
    }
  }
}

TEST_P(Conformance, CorruptOrForeignStateIsRejectedAndChangesNothing) {
  StrategyInstance s = make(test::make_problem());
  const SyntheticCost J(s.problem());
  run(s, 1, 17, J);
  std::string state;
  ASSERT_TRUE(s.save_state(&state).ok());
  ASSERT_GT(state.size(), 8u);
  const Theta before = ask(s);

  std::vector<std::string> bad = {"", "garbage", state.substr(0, state.size() / 2), state.substr(0, state.size() - 1),
                                  state + "trailing"};
  for (std::size_t pos : {std::size_t{3}, state.size() / 3, state.size() / 2, state.size() - 3}) {
    std::string flipped = state;
    flipped[pos] = static_cast<char>(flipped[pos] ^ 0x01);
    bad.push_back(flipped);
  }
  for (const std::string& b : bad) {
    const StrategyStatus st = s.load_state(b);
    EXPECT_FALSE(st.ok()) << "accepted a corrupt state of " << b.size() << " bytes";
    EXPECT_FALSE(st.message.empty());
    EXPECT_TRUE(test::bitwise_equal(ask(s), before)) << "a rejected load must leave the strategy as it was";
  }

  // A state of the same plugin for another problem (stops: 8 adapted components) is foreign.
  StrategyInstance other = make(test::make_problem(Mapping::stops));
  std::string other_state;
  ASSERT_TRUE(other.save_state(&other_state).ok());
  EXPECT_FALSE(s.load_state(other_state).ok());
  // So is the state of any other plugin.
  for (const StrategyPlugin& p : discovered()) {
    if (p.id == GetParam().id) continue;
    StrategyCreate c = StrategyInstance::create(p, test::make_problem());
    ASSERT_TRUE(c.ok()) << c.error.message;
    std::string foreign;
    ASSERT_TRUE(c.instance->save_state(&foreign).ok());
    const StrategyStatus st = s.load_state(foreign);
    EXPECT_FALSE(st.ok()) << "accepted the state of " << p.id;
  }
  EXPECT_TRUE(test::bitwise_equal(ask(s), before));
}

TEST_P(Conformance, BadOptionsAreRejectedNamingTheOption) {
  std::vector<std::string> cases = {"definitely_not_an_option: 1\n"};
  if (GetParam().id == "nelder_mead" || GetParam().id == "r2r_dm")  // a known option next to an unknown one
    cases.push_back("tol_x: 1e-9\ndefinitely_not_an_option: x\n");
  for (const std::string& options : cases) {
    StrategyCreate c = StrategyInstance::create(GetParam(), test::make_problem(Mapping::paper, options));
    ASSERT_FALSE(c.ok()) << options;
    EXPECT_EQ(c.error.kind, PluginErrorKind::create_failed);
    EXPECT_EQ(c.error.plugin_code, R2R_ERR_INVALID_OPTIONS);
    EXPECT_NE(c.error.message.find("definitely_not_an_option"), std::string::npos) << c.error.message;
    EXPECT_NE(c.error.message.find(GetParam().file.filename().string()), std::string::npos) << c.error.message;
  }
  for (const char* options : {"[unclosed", "- a\n- list\n", "just a scalar"}) {
    StrategyCreate c = StrategyInstance::create(GetParam(), test::make_problem(Mapping::paper, options));
    ASSERT_FALSE(c.ok()) << options;
    EXPECT_EQ(c.error.plugin_code, R2R_ERR_INVALID_OPTIONS) << c.error.message;
  }
}

TEST_P(Conformance, RawAbiRejectsBadArguments) {
  const r2r_strategy_api* api = GetParam().api;
  // A null problem, and the trampolines' argument checks, straight through the C table.
  r2r_error err{};
  EXPECT_EQ(api->create(nullptr, &err), nullptr);
  EXPECT_NE(err.code, R2R_OK);

  r2r_problem p{};
  p.struct_size = sizeof p;
  const StrategyProblem sp = test::make_problem();
  for (int j = 1; j <= 9; ++j) p.theta_nominal[j - 1] = sp.theta_nominal(j);
  const std::vector<int> adapted = sp.adapted_or_default();
  const std::vector<std::int32_t> a32(adapted.begin(), adapted.end());
  const std::vector<double> lo(a32.size(), 0.5), hi(a32.size(), 2.0);
  p.adapted = a32.data();
  p.n_adapted = a32.size();
  p.lower = lo.data();
  p.upper = hi.data();
  p.initial_step = 0.05;
  r2r_strategy_handle* h = api->create(&p, &err);
  ASSERT_NE(h, nullptr) << err.message;
  double theta[9];
  EXPECT_EQ(api->ask(h, theta, 8, &err), R2R_ERR_INVALID_ARGUMENT);
  EXPECT_NE(std::strlen(err.message), 0u);
  EXPECT_EQ(api->ask(h, nullptr, 9, &err), R2R_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(api->tell(h, nullptr, &err), R2R_ERR_INVALID_ARGUMENT);
  double cost = 0;
  EXPECT_EQ(api->best(h, theta, 9, nullptr, &err), R2R_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(api->best(h, theta, 9, &cost, &err), R2R_OK);
  EXPECT_EQ(api->save_state(h, nullptr, nullptr, &err), R2R_ERR_INVALID_ARGUMENT);
  const auto refuse = [](void*, const char*, std::size_t) -> std::int32_t { return 1; };
  EXPECT_EQ(api->save_state(h, refuse, nullptr, &err), R2R_ERR_IO);
  // A 1.0 host (its r2r_problem ends before the θ10 fields, it asks θ1..θ9): accepted, the model of §3.
  r2r_problem v10 = p;
  v10.struct_size = static_cast<std::uint32_t>(offsetof(r2r_problem, theta10_nominal));
  r2r_strategy_handle* h10 = api->create(&v10, &err);
  ASSERT_NE(h10, nullptr) << err.message;
  double theta9[9];
  EXPECT_EQ(api->ask(h10, theta9, 9, &err), R2R_OK) << err.message;
  EXPECT_EQ(theta9[0], sp.theta_nominal(1));
  api->destroy(h10);
  r2r_problem old = p;
  old.struct_size = 8;  // a host older than any ABI
  EXPECT_EQ(api->create(&old, &err), nullptr);
  EXPECT_EQ(err.code, R2R_ERR_INVALID_ARGUMENT);
  api->destroy(h);
  api->destroy(nullptr);
}

// The extended model (§11): θ10 is searched in units of theta10_scale from θ10,nom, within its own bounds, by
// every first-party strategy. Here θ10,nom = 1 unit, bounds [0, 4], and the cost's optimum is at 1.5 units.
TEST_P(Conformance, ExtendedModelSearchesThetaTenInItsUnits) {
  StrategyProblem p = test::make_problem(Mapping::stops);
  p.eddy = true;
  p.theta_nominal(10) = p.theta10_scale;
  ASSERT_EQ(p.adapted_or_default().back(), 10);
  StrategyInstance s = make(p);
  const Theta first = ask(s);
  EXPECT_TRUE(test::bitwise_equal(first, p.theta_nominal)) << test::describe(first);  // op 1 at θ_nom, θ10 too
  SyntheticCost J(p);
  J.target.back() = 1.5;  // units
  bool moved = false;
  double best_J = kInf;
  for (int k = 1; k <= 80; ++k) {
    const Theta t = ask(s);
    const double x10 = t(10) / p.theta10_scale;
    moved = moved || x10 != 1.0;
    if (tell(s, k, t, J(t))) {
      EXPECT_GE(x10, 0.0);
      EXPECT_LE(x10, 4.0);
      best_J = std::min(best_J, J(t));
    }
  }
  EXPECT_TRUE(moved) << GetParam().id << " never moved θ10";
  EXPECT_LT(best_J, J(first)) << GetParam().id;
}

TEST_P(Conformance, InstancesAreIndependent) {
  // Interleaving two instances on different costs gives each the asks it gives alone: no shared state.
  const StrategyProblem p = test::make_problem();
  const SyntheticCost J1(p);
  const auto J2 = [&](const Theta& t) { return 2.0 * J1(t) + 0.5; };
  StrategyInstance solo1 = make(p), solo2 = make(p);
  const std::vector<Theta> asks1 = run(solo1, 1, 60, J1), asks2 = run(solo2, 1, 60, J2);
  StrategyInstance a = make(p), b = make(p);
  for (int k = 0; k < 60; ++k) {
    const Theta ta = ask(a), tb = ask(b);
    ASSERT_TRUE(test::bitwise_equal(ta, asks1[static_cast<std::size_t>(k)])) << k;
    ASSERT_TRUE(test::bitwise_equal(tb, asks2[static_cast<std::size_t>(k)])) << k;
    tell(a, k + 1, ta, J1(ta));
    tell(b, k + 1, tb, J2(tb));
  }
}

TEST_P(Conformance, MovedFromInstanceFailsCleanly) {
  StrategyInstance a = make(test::make_problem());
  StrategyInstance b = std::move(a);
  Theta t;
  EXPECT_TRUE(b.ask(&t).ok());
  EXPECT_EQ(a.ask(&t).code, R2R_ERR_PROTOCOL);  // NOLINT(bugprone-use-after-move): that is the test
}

INSTANTIATE_TEST_SUITE_P(Plugins, Conformance, ::testing::ValuesIn(discovered()),
                         [](const ::testing::TestParamInfo<StrategyPlugin>& info) { return info.param.id; });
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(Conformance);  // PluginDirectory fails if nothing was found

}  // namespace
}  // namespace r2r
