// The extended model of §11 (θ10 = 1/R_e, the eddy loop): θ10 = 0 is §3's arithmetic bit for bit, θ10 enters
// the predicted current and the voltage exactly as î = ŷ2 + θ10 ẋ3, u_ff = ẋ3 + θ7 î, and the extended model
// integrated under u_ff follows x1_ref and draws î (flatness round trip). The integrator (tests/support) shares
// nothing with the library.
#include <gtest/gtest.h>

#include <cmath>

#include "r2r/control/flat_controller.hpp"
#include "r2r/model/device.hpp"
#include "support/identifiable_model.hpp"

namespace r2r {
namespace {

using testing::integrate_identifiable;

Theta with_eddy(Theta th, double epsilon) {
  th(10) = epsilon / th(7);  // ε = R/R_e = θ10 R
  return th;
}

// §3 evaluated in the order its text gives, with no θ10 anywhere: what FlatController computed before θ10.
void section3_point(const Theta& th, const FlatInversion& inv, double t, double* y2, double* u) {
  const FlatInversion::Reference r = FlatInversion::reference(th, inv.shape(t));
  const double q = -th(1) * r.x1 - th(2) * r.x1d - th(3) - r.x1dd;
  const double q_dot = -th(1) * r.x1d - th(2) * r.x1dd - r.x1ddd;
  const double X = std::sqrt(2.0 * q / th(4));
  const double x3 = r.a * X;
  const double x3_dot = r.a_dot * X + r.a * q_dot / (th(4) * X);
  *y2 = x3 * (r.x1 + th(5) / (1.0 - x3 / th(6)));
  *u = x3_dot + th(7) * *y2;
}

TEST(ExtendedModel, ThetaTenZeroIsSectionThreeBitForBit) {
  const Timeline tl;
  const FlatInversion inv(tl);
  const FlatController fc(tl, SupplyLimits{});
  for (const Theta& th : {theta_of(Rho::nominal()), theta_of(device_rho(1, 0)), theta_of(device_rho(1, 7))}) {
    ASSERT_EQ(th(10), 0.0);
    Profile p;
    ASSERT_TRUE(fc.compute(th, &p).ok());
    for (int k = 0; k < tl.samples(); ++k) {
      const auto s = static_cast<std::size_t>(k);
      double y2 = 0, u = 0, unused = 0;
      section3_point(th, inv, tl.t(k), &y2, &unused);
      section3_point(th, inv, tl.t(k) + 0.5 * tl.dt(), &unused, &u);
      ASSERT_EQ(p.y2_hat[s], y2) << "sample " << k;  // bitwise, not within a tolerance
      ASSERT_EQ(p.u_ff[s], u) << "sample " << k;
    }
  }
}

TEST(ExtendedModel, EddyLoopAddsThetaTenTimesFluxRateToCurrentAndVoltage) {
  const Timeline tl;
  const FlatInversion inv(tl);
  const FlatController fc(tl, SupplyLimits{});
  const Theta plain = theta_of(device_rho(1, 3));
  const Theta eddy = with_eddy(plain, 0.05);
  Profile p0, p1;
  ASSERT_TRUE(fc.compute(plain, &p0).ok());
  ASSERT_TRUE(fc.compute(eddy, &p1).ok());
  double largest = 0.0;
  for (int k = 0; k < tl.samples(); ++k) {
    const auto s = static_cast<std::size_t>(k);
    FlatPoint at, mid;
    ASSERT_TRUE(inv.at(plain, tl.t(k), &at));
    ASSERT_TRUE(inv.at(plain, tl.t(k) + 0.5 * tl.dt(), &mid));
    // The flux trajectory is θ10's business only through the current: x1, x3, ẋ3 are unchanged.
    EXPECT_NEAR(p1.y2_hat[s], p0.y2_hat[s] + eddy(10) * at.x3_dot, 1e-15) << "sample " << k;   // A
    EXPECT_NEAR(p1.u_ff[s], p0.u_ff[s] + eddy(7) * eddy(10) * mid.x3_dot, 1e-12) << "sample " << k;  // V
    EXPECT_EQ(p1.y1_hat[s], p0.y1_hat[s]);
    largest = std::max(largest, std::abs(p1.y2_hat[s] - p0.y2_hat[s]));
  }
  // ẋ3 reaches ~30 V·s/s in motion: with θ10 = 1e-3 S the eddy current is tens of mA, far above rounding.
  EXPECT_GT(largest, 1e-3);
}

TEST(ExtendedModel, NegativeThetaTenIsInfeasibleWithItsName) {
  const FlatController fc(Timeline{}, SupplyLimits{});
  Theta th = theta_of(Rho::nominal());
  th(10) = -1e-4;
  Profile p;
  const Feasibility f = fc.compute(th, &p);
  EXPECT_FALSE(f.ok());
  EXPECT_NE(f.reason.find("theta10"), std::string::npos) << f.reason;
  th(10) = std::nan("");
  EXPECT_FALSE(fc.compute(th, &p).ok());
}

TEST(ExtendedModel, FlatnessRoundTripReproducesReferenceAndCoilCurrent) {
  // The extended model with its stops, integrated under the continuous u_ff(θ̂) of θ̂ = θ, follows x1_ref and
  // draws î = ŷ2 + θ10 ẋ3, at ε = 0.02, 0.05, 0.1.
  const Timeline tl;
  const FlatInversion inv(tl);
  const FlatController fc(tl, SupplyLimits{});
  for (double epsilon : {0.02, 0.05, 0.1}) {
    for (const Theta& plain : {theta_of(Rho::nominal()), theta_of(device_rho(1, 0))}) {
      const Theta th = with_eddy(plain, epsilon);
      Profile p;
      ASSERT_TRUE(fc.compute(th, &p).ok());
      auto u = [&](double t) {
        FlatPoint fp;
        EXPECT_TRUE(inv.at(th, t, &fp));
        return fp.u;
      };
      std::vector<double> x1(800), i(800);
      integrate_identifiable(th, tl, u, &x1, &i);
      const double stroke = th(8) - th(9);  // H⁻¹
      double worst_current = 0.0;
      for (int k = 0; k < 800; ++k) {
        const auto s = static_cast<std::size_t>(k);
        // 1e-6 of the stroke in x1 is 1 nm of gap; 1e-6 A of current (the plain model's round trip holds both).
        ASSERT_NEAR(x1[s], p.y1_hat[s], 1e-6 * stroke) << "epsilon " << epsilon << " sample " << k;
        ASSERT_NEAR(i[s], p.y2_hat[s], 1e-6) << "epsilon " << epsilon << " sample " << k;
        worst_current = std::max(worst_current, std::abs(i[s] - p.y2_hat[s]));
      }
      // The plain prediction would be off by the eddy current itself: the round trip does see θ10.
      Profile plain_profile;
      ASSERT_TRUE(fc.compute(plain, &plain_profile).ok());
      double eddy_current = 0.0;
      for (std::size_t s = 0; s < 800; ++s) eddy_current = std::max(eddy_current, std::abs(i[s] - plain_profile.y2_hat[s]));
      EXPECT_GT(eddy_current, 100.0 * worst_current + 1e-4) << "epsilon " << epsilon;
    }
  }
}

}  // namespace
}  // namespace r2r
