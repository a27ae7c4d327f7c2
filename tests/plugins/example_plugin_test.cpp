// The out-of-tree example plugin, built against the installed SDK by scripts/build-example-plugin.sh (ctest
// fixture example_plugin_build), loaded with the host's loader and run.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "r2r/adapt/strategy_host.hpp"
#include "test_host.hpp"

#ifndef R2R_EXAMPLE_PLUGIN_DIR
#error "R2R_EXAMPLE_PLUGIN_DIR must name the example's plugin directory"
#endif

namespace r2r {
namespace {

TEST(ExamplePlugin, LoadsAndAdapts) {
  const PluginLoad l = find_strategy("coordinate_search", {R2R_EXAMPLE_PLUGIN_DIR});
  ASSERT_TRUE(l.ok()) << l.error.message;
  EXPECT_EQ(l.plugin->version, "0.1.0");
  StrategyCreate c = StrategyInstance::create(*l.plugin, test::make_problem());
  ASSERT_TRUE(c.ok()) << c.error.message;
  StrategyInstance& s = *c.instance;
  const test::SyntheticCost J(s.problem());
  const double J0 = J(s.problem().theta_nominal);
  std::string mid_state;
  Theta mid_ask;
  for (int op = 1; op <= 60; ++op) {
    Theta t;
    ASSERT_TRUE(s.ask(&t).ok());
    ASSERT_TRUE(s.problem().in_bounds(t));
    if (op == 30) {
      ASSERT_TRUE(s.save_state(&mid_state).ok());
      mid_ask = t;
    }
    test::SyntheticOperation o(op, t, J(t));
    ASSERT_TRUE(s.tell(o.obs).ok());
  }
  Theta best;
  double cost = 0;
  ASSERT_TRUE(s.best(&best, &cost).ok());
  EXPECT_LT(cost, 0.5 * J0);

  StrategyCreate fresh = StrategyInstance::create(*l.plugin, test::make_problem());
  ASSERT_TRUE(fresh.ok());
  ASSERT_TRUE(fresh.instance->load_state(mid_state).ok());
  Theta t;
  ASSERT_TRUE(fresh.instance->ask(&t).ok());
  EXPECT_TRUE(test::bitwise_equal(t, mid_ask));
  EXPECT_FALSE(fresh.instance->load_state("garbage").ok());
}

TEST(ExamplePlugin, RejectsUnknownOptions) {
  const PluginLoad l = find_strategy("coordinate_search", {R2R_EXAMPLE_PLUGIN_DIR});
  ASSERT_TRUE(l.ok()) << l.error.message;
  const StrategyCreate c = StrategyInstance::create(*l.plugin, test::make_problem(Mapping::paper, "shrnk: 0.3\n"));
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error.message.find("unknown option 'shrnk'"), std::string::npos) << c.error.message;
  EXPECT_NE(c.error.message.find("allowed: shrink"), std::string::npos) << c.error.message;
}

}  // namespace
}  // namespace r2r
