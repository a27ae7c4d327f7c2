// The consistency verdict (`theta_inconsistent`, adapt/consistency.hpp) on constructed cases: raised where a
// converged θ̂'s held-open part contradicts the held-open model beyond its spread and tolerance, not raised
// where it agrees, while the strategy converges, before the warm-up, on an untrusted model, or on a component
// the strategy does not adapt.
#include "r2r/adapt/consistency.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "r2r/model/rho.hpp"

namespace r2r {
namespace {

Theta nominal() { return theta_of(Rho::nominal()); }

HeldOpenModel held_of(const Theta& t, double theta10 = 0.0) {
  return {{t(5), t(6), t(8), theta10}, {0.0, 0.0, 0.0, 0.0}};
}

AdequacyOptions options() {
  AdequacyOptions o;
  o.consistency = true;
  o.warmup = 10;
  o.window = 5;
  o.consistency_tolerance = 0.1;
  o.consistency_theta10 = 1e-3;
  return o;
}

AdequacyState at_floor() {
  AdequacyState a;
  a.ratio = 1.2;  // J at the noise floor: the J alarm quiet
  return a;
}

const std::vector<int> kStops{1, 2, 3, 4, 5, 6, 8, 9};

// `operations` judged operations of θ̂ = `played` against `held`; the state after the last.
ConsistencyState run(ConsistencyMonitor& m, const Theta& played, const HeldOpenModel& held, int operations,
                     const AdequacyState& a = at_floor(), bool trusted = true, std::int64_t* first = nullptr) {
  for (int k = 1; k <= operations; ++k) {
    m.observe(k, played, held, trusted, a, k);
    if (first != nullptr && m.state().raised && *first == 0) *first = k;
  }
  return m.state();
}

TEST(Consistency, AgreeingThetaIsNotRaised) {
  ConsistencyMonitor m(options(), kStops);
  Theta played = nominal();
  played(5) *= 1.05;  // within the tolerance of 10 %
  const ConsistencyState s = run(m, played, held_of(nominal()), 40);
  EXPECT_FALSE(s.inconsistent);
  EXPECT_TRUE(s.compared);
  EXPECT_TRUE(s.converged);
  EXPECT_NEAR(s.deviation[0], 0.05, 1e-12);
  EXPECT_EQ(s.worst, 5);
  EXPECT_NEAR(s.excess, 0.5, 1e-12);
}

TEST(Consistency, ContradictingThetaAtTheFloorIsRaisedAfterTheWarmup) {
  ConsistencyMonitor m(options(), kStops);
  Theta played = nominal();
  played(8) *= 0.85;  // 15 % off the held-open θ8
  std::int64_t first = 0;
  const ConsistencyState s = run(m, played, held_of(nominal()), 40, at_floor(), true, &first);
  EXPECT_TRUE(s.inconsistent);
  EXPECT_EQ(first, 11);  // the first operation past the warm-up of 10 (the window is full from operation 5)
  EXPECT_EQ(s.since, 11);
  EXPECT_EQ(s.worst, 8);
  EXPECT_NEAR(s.deviation[2], -0.15, 1e-12);
  EXPECT_NEAR(s.excess, 1.5, 1e-12);
}

TEST(Consistency, TheSpreadOfTheHeldOpenModelWidensTheAllowance) {
  ConsistencyMonitor m(options(), kStops);
  Theta played = nominal();
  played(5) *= 1.15;
  HeldOpenModel held = held_of(nominal());
  held.spread[0] = 0.08 * nominal()(5);  // the reading model's own ±8 %
  const ConsistencyState s = run(m, played, held, 40);
  EXPECT_FALSE(s.inconsistent);
  EXPECT_NEAR(s.allowed[0], 0.18, 1e-12);
}

TEST(Consistency, NotRaisedWhileTheStrategyConverges) {
  ConsistencyMonitor m(options(), kStops);
  Theta played = nominal();
  played(6) *= 1.3;
  AdequacyState converging = at_floor();
  converging.ratio = 40.0;
  converging.converging = true;  // J still falling: "not converged", the J monitor's own verdict
  ConsistencyState s = run(m, played, held_of(nominal()), 40, converging);
  EXPECT_FALSE(s.inconsistent);
  EXPECT_FALSE(s.converged);
  EXPECT_GT(s.excess, 1.0);  // the deviation is reported all the same
  m.observe(41, played, held_of(nominal()), true, at_floor(), 41);
  EXPECT_TRUE(m.state().inconsistent);
  EXPECT_TRUE(m.state().raised);
}

TEST(Consistency, NotComparedOnAnUntrustedModel) {
  ConsistencyMonitor m(options(), kStops);
  Theta played = nominal();
  played(5) *= 2.0;
  const ConsistencyState s = run(m, played, held_of(nominal()), 40, at_floor(), false);
  EXPECT_FALSE(s.inconsistent);
  EXPECT_FALSE(s.compared);
  EXPECT_TRUE(std::isnan(s.excess));
}

TEST(Consistency, OnlyAdaptedComponentsAreCompared) {
  // Under `paper` θ8 is not adapted: θ̂8 is θ_nom's, and a device's own θ8 is no contradiction.
  ConsistencyMonitor m(options(), {1, 2, 3, 4, 5, 6});
  Theta played = nominal();
  played(8) *= 0.8;
  const ConsistencyState s = run(m, played, held_of(nominal()), 40);
  EXPECT_FALSE(s.inconsistent);
  EXPECT_TRUE(std::isnan(s.deviation[2]));
  EXPECT_TRUE(std::isnan(s.deviation[3]));
}

TEST(Consistency, Theta10IsComparedInSiemens) {
  std::vector<int> eddy = kStops;
  eddy.push_back(Theta::kEddy);
  ConsistencyMonitor m(options(), eddy);
  Theta played = nominal();
  played(Theta::kEddy) = 2.5e-3;  // the held-open segments see 0.5 mS: 2 mS beyond, allowed 1 mS
  const ConsistencyState s = run(m, played, held_of(nominal(), 0.5e-3), 40);
  EXPECT_TRUE(s.inconsistent);
  EXPECT_EQ(s.worst, Theta::kEddy);
  EXPECT_NEAR(s.deviation[3], 2e-3, 1e-12);
}

TEST(Consistency, ClearedOnceTheThetaAgreesAgain) {
  ConsistencyMonitor m(options(), kStops);
  Theta off = nominal();
  off(5) *= 1.2;
  EXPECT_TRUE(run(m, off, held_of(nominal()), 40).inconsistent);
  int cleared_at = 0;
  for (int k = 41; k <= 60 && cleared_at == 0; ++k)
    if (m.observe(k, nominal(), held_of(nominal()), true, at_floor(), k).cleared) cleared_at = k;
  EXPECT_EQ(cleared_at, 43);  // the window's median (5 operations) agrees from the third agreeing one
  EXPECT_FALSE(m.state().inconsistent);
  EXPECT_EQ(m.state().since, 0);
}

TEST(Consistency, ANonFiniteThetaIsNeverCompared) {
  ConsistencyMonitor m(options(), kStops);
  Theta played = nominal();
  played(5) = std::nan("");
  const ConsistencyState s = run(m, played, held_of(nominal()), 40);
  EXPECT_FALSE(s.inconsistent);
  EXPECT_FALSE(s.compared);
}

TEST(Consistency, NotForATheta_hatChosenForTheImpact) {
  EXPECT_FALSE(theta_models_current("r2r_dm"));
  EXPECT_TRUE(theta_models_current("nelder_mead"));
  EXPECT_TRUE(theta_models_current("ceres"));
}

TEST(Consistency, BadOptionsAreRefused) {
  AdequacyOptions o;
  o.consistency_tolerance = 0.0;
  EXPECT_NE(o.validate().find("consistency_tolerance: must be > 0"), std::string::npos);
  o = {};
  o.consistency_theta10 = -1.0;
  EXPECT_NE(o.validate().find("consistency_theta10: must be > 0 S"), std::string::npos);
}

}  // namespace
}  // namespace r2r
