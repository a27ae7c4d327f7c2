// StrategyProblem: defaults, validation, bounds.
#include <cmath>

#include <gtest/gtest.h>

#include "r2r/adapt/strategy_problem.hpp"
#include "r2r/model/rho.hpp"

namespace r2r {
namespace {

StrategyProblem nominal(Mapping m) {
  StrategyProblem p;
  p.theta_nominal = theta_of(Rho::nominal());
  p.mapping = m;
  return p;
}

TEST(StrategyProblem, DefaultsFollowTheMapping) {
  EXPECT_EQ(nominal(Mapping::paper).adapted_or_default(), (std::vector<int>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(nominal(Mapping::stops).adapted_or_default(), (std::vector<int>{1, 2, 3, 4, 5, 6, 8, 9}));
  EXPECT_EQ(nominal(Mapping::stops).lower_or_default(), std::vector<double>(8, defaults::kBoundLower));
  EXPECT_EQ(nominal(Mapping::paper).upper_or_default(), std::vector<double>(6, defaults::kBoundUpper));
  EXPECT_EQ(nominal(Mapping::paper).validate(), "");
}

TEST(StrategyProblem, ValidateNamesEveryProblem) {
  StrategyProblem p = nominal(Mapping::paper);
  p.adapted = {1, 7, 11, 1, 10};  // θ10 without the extended model
  p.lower = {0.5};
  p.initial_step = 0;
  const std::string m = p.validate();
  EXPECT_NE(m.find("θ7 (R) is measured"), std::string::npos) << m;
  EXPECT_NE(m.find("not a θ index 1..10"), std::string::npos) << m;
  EXPECT_NE(m.find("θ10 (the eddy loop) is adapted only with the extended model"), std::string::npos) << m;
  EXPECT_NE(m.find("listed more than once"), std::string::npos) << m;
  EXPECT_NE(m.find("bounds: 1 lower"), std::string::npos) << m;
  EXPECT_NE(m.find("initial_step"), std::string::npos) << m;

  p = nominal(Mapping::paper);
  p.lower.assign(6, 1.1);  // excludes θ_nom
  EXPECT_NE(p.validate().find("contain the start x = 1"), std::string::npos) << p.validate();
}

TEST(StrategyProblem, ThetaTenIsBoundedInUnitsOfItsScale) {
  StrategyProblem p = nominal(Mapping::stops);
  p.eddy = true;
  EXPECT_EQ(p.validate(), "");
  EXPECT_EQ(p.adapted_or_default().back(), 10);
  EXPECT_EQ(p.lower_or_default().back(), 0.0);  // [0, 4] units of theta10_scale
  EXPECT_EQ(p.upper_or_default().back(), 4.0);
  Theta t = p.theta_nominal;
  t(10) = 4.0 * p.theta10_scale;
  EXPECT_TRUE(p.in_bounds(t));
  t(10) = 4.01 * p.theta10_scale;
  int j = 0;
  EXPECT_FALSE(p.in_bounds(t, &j));
  EXPECT_EQ(j, 10);
  p.theta_nominal(10) = 5.0 * p.theta10_scale;  // a start outside [0, 4] units
  EXPECT_NE(p.validate().find("bounds of θ10"), std::string::npos) << p.validate();
  p.eddy = false;
  p.adapted = {1, 2};
  EXPECT_NE(p.validate().find("needs the extended model"), std::string::npos) << p.validate();
}

TEST(StrategyProblem, InBoundsOnTheRatio) {
  const StrategyProblem p = nominal(Mapping::paper);
  Theta t = p.theta_nominal;
  EXPECT_TRUE(p.in_bounds(t));
  t(3) = p.theta_nominal(3) * 2.0;  // θ3 < 0: the ratio is what is bounded
  EXPECT_TRUE(p.in_bounds(t));
  t(3) = p.theta_nominal(3) * 2.01;
  int j = 0;
  EXPECT_FALSE(p.in_bounds(t, &j));
  EXPECT_EQ(j, 3);
  t = p.theta_nominal;
  t(5) = std::nan("");
  EXPECT_FALSE(p.in_bounds(t, &j));
  EXPECT_EQ(j, 5);
  t = p.theta_nominal;
  t(9) = 1e9;  // not adapted under paper: not checked
  EXPECT_TRUE(p.in_bounds(t));
}

}  // namespace
}  // namespace r2r
