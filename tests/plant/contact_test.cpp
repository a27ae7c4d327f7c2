// Contact classification (§2, §6): grazing arrival, lift within the contact resolution and re-touch, take-off
// beyond it (a bounce), and restitution.
#include <gtest/gtest.h>

#include "r2r/model/device.hpp"
#include "support/operation.hpp"

namespace r2r {
namespace {

using testing::operate;
using testing::play;

class ContactIntegrators : public ::testing::TestWithParam<Integrator> {};

TEST_P(ContactIntegrators, GrazingArrivalWithASmallMarginIsOneSoftContactSequence) {
  // With the exact model the armature arrives with v ≈ 0 and net force ≈ 0 (the flux is the closed balance at
  // t_ref); a 2 % margin then presses it only lightly.
  Timeline tl;
  tl.margin = 0.02;
  const Rho rho = Rho::nominal();
  const auto r = operate(rho, theta_of(rho), testing::with_integrator(GetParam()), tl);
  const OperationMetrics& m = r.metrics;
  ASSERT_FALSE(r.trace.impacts.empty());
  EXPECT_LT(m.v_c_first, 5e-3);  // m/s
  EXPECT_EQ(m.bounces, 0);       // whatever it does at the stop stays within 1 µm
  EXPECT_TRUE(m.closed_in_window);
  EXPECT_NEAR(m.t_c, r.trace.impacts.front().t, 1e-12);  // no take-off: the first contact starts the final sequence
  for (std::size_t k = 0; k < r.trace.z.size(); ++k)
    if (tl.t(static_cast<int>(k)) > r.trace.impacts.front().t) {
      EXPECT_LT(r.trace.z[k] - rho.z_min, 1e-6);
    }
}

TEST_P(ContactIntegrators, HoveringWithoutMarginIsClassifiedByItsTrajectory) {
  // No margin: the armature hovers at the stop with almost no net force and may drift off; whatever it does, the
  // record must say what the trajectory did.
  Timeline tl;
  tl.margin = 0.0;
  const Rho rho = Rho::nominal();
  const auto r = operate(rho, theta_of(rho), testing::with_integrator(GetParam()), tl);
  ASSERT_FALSE(r.trace.impacts.empty());
  EXPECT_LT(r.metrics.v_c_first, 5e-3);
  // Bounces counted from the sampled trajectory alone, independently of the integrator's take-off events:
  // each departure from the stop beyond the contact resolution after the first contact is one (no departure
  // can go beyond 1 µm and back within one 10 µs sample at these forces: < 0.03 µm). A classification that
  // called a lift within the resolution a bounce, or missed one beyond it, disagrees with this count.
  const double resolution = testing::with_integrator(GetParam()).contact.resolution;
  int departures = 0;
  bool away = false;
  double highest_after_contact = 0;
  for (std::size_t k = 0; k < r.trace.z.size(); ++k) {
    if (tl.t(static_cast<int>(k)) <= r.trace.impacts.front().t) continue;
    const double gap = r.trace.z[k] - rho.z_min;
    highest_after_contact = std::max(highest_after_contact, gap);
    if (gap > resolution && !away) ++departures;
    away = gap > resolution;
  }
  EXPECT_EQ(r.metrics.bounces, departures) << "highest gap after the first contact " << highest_after_contact << " m";
  EXPECT_EQ(r.metrics.bounces > 0, highest_after_contact > resolution);
  if (!std::isnan(r.metrics.t_c) && r.metrics.bounces > 0) {
    EXPECT_GT(r.metrics.t_c, r.trace.take_offs.back());
  }
}

// The nominal landing, then a short voltage dip of `depth` volts for `samples` samples after it.
std::vector<double> landing_with_dip(double depth, int samples) {
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile p;
  EXPECT_TRUE(fc.compute(theta_of(Rho::nominal()), &p).ok());
  std::vector<double> u = p.u;
  for (int k = 0; k < samples; ++k) u[static_cast<std::size_t>(700 + k)] -= depth;
  return u;
}

TEST_P(ContactIntegrators, LiftWithinResolutionIsNoTakeOff) {
  const auto r = play(Rho::nominal(), landing_with_dip(48.0, 8), testing::with_integrator(GetParam()));
  double lift = 0;
  for (std::size_t k = 700; k < 800; ++k) lift = std::max(lift, r.trace.z[k]);
  ASSERT_GT(lift, 1e-9);   // it did leave the stop...
  ASSERT_LT(lift, 1e-6);   // ...but stayed within the contact resolution
  EXPECT_EQ(r.metrics.bounces, 0);
  EXPECT_GE(r.metrics.impacts, 2);  // the re-touch is an arrival in free motion
  EXPECT_NEAR(r.metrics.t_c, r.trace.impacts.front().t, 1e-12);
  EXPECT_TRUE(r.metrics.closed_in_window);
}

TEST_P(ContactIntegrators, LiftBeyondResolutionIsABounceAndMovesTheContactTime) {
  const auto r = play(Rho::nominal(), landing_with_dip(48.0, 12), testing::with_integrator(GetParam()));
  double lift = 0;
  for (std::size_t k = 700; k < 800; ++k) lift = std::max(lift, r.trace.z[k]);
  ASSERT_GT(lift, 1e-6);
  EXPECT_EQ(r.metrics.bounces, 1);
  ASSERT_GE(r.trace.impacts.size(), 2u);
  EXPECT_GT(r.metrics.t_c, r.trace.take_offs.front());  // the final sequence starts after the take-off
  EXPECT_GT(r.metrics.t_c, r.trace.impacts.front().t);
}

TEST_P(ContactIntegrators, RestitutionGivesBouncesAndStickingEndsThem) {
  SimOptions so = testing::with_integrator(GetParam());
  so.contact.restitution = 0.5;
  const auto r = play(Rho::nominal(), std::vector<double>(800, 30.0), so);
  ASSERT_GE(r.trace.impacts.size(), 2u);
  // Each rebound leaves at e·|v|; the next arrival is at most as fast as that (the magnet pulls it back).
  EXPECT_LT(r.trace.impacts[1].speed, 0.5 * r.trace.impacts[0].speed * 1.0001);
  EXPECT_GE(r.metrics.bounces, 1);
  EXPECT_TRUE(r.metrics.closed_in_window);
  EXPECT_GT(r.metrics.t_c, r.trace.take_offs.back());
}

// Held closed with the 20 % margin, five samples at −48 V bring the flux just below the balance and the next
// samples (−31 V, then +48 V) back above it: the net force turns away from the stop for about a microsecond,
// the armature lifts by ~1e-13 m and re-touches within the next sample interval.
std::vector<double> micro_lift_profile() {
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile p;
  EXPECT_TRUE(fc.compute(theta_of(Rho::nominal()), &p).ok());
  std::vector<double> u = p.u;
  for (int k = 740; k < 745; ++k) u[static_cast<std::size_t>(k)] = -48.0;
  u[745] = -31.0;
  for (int k = 746; k < 754; ++k) u[static_cast<std::size_t>(k)] = 48.0;
  return u;
}

TEST(Contact, LiftAndRetouchWithinOneSampleIsAnArrivalButNoBounceInBothIntegrators) {
  const auto fast = play(Rho::nominal(), micro_lift_profile(), testing::with_integrator(Integrator::fast));
  const auto cvode = play(Rho::nominal(), micro_lift_profile(), testing::with_integrator(Integrator::cvode));
  for (const auto* r : {&fast, &cvode}) {
    ASSERT_EQ(r->trace.impacts.size(), 3u);  // landing, its micro re-touch, and the one provoked here
    const double t = r->trace.impacts.back().t;
    EXPECT_GT(t, 7.45e-3);
    EXPECT_LT(t, 7.47e-3);
    EXPECT_LT(r->trace.impacts.back().speed, 1e-4);  // m/s
    double lift = 0;
    for (std::size_t k = 741; k < 800; ++k) lift = std::max(lift, r->trace.z[k]);
    EXPECT_LT(lift, 1e-9);  // m
    EXPECT_EQ(r->metrics.bounces, 0);
    EXPECT_NEAR(r->metrics.t_c, r->trace.impacts.front().t, 1e-12);
    EXPECT_TRUE(r->metrics.closed_in_window);
  }
  // The two integrators see the same micro-event at the same instant.
  EXPECT_NEAR(fast.trace.impacts.back().t, cvode.trace.impacts.back().t, 0.1e-6);
}

INSTANTIATE_TEST_SUITE_P(Plant, ContactIntegrators, ::testing::Values(Integrator::fast, Integrator::cvode),
                         [](const auto& info) { return std::string(to_string(info.param)); });

}  // namespace
}  // namespace r2r
