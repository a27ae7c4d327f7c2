// Flatness round trip (§3): the identifiable model, with its stops at θ8 and θ9, integrated under u_ff(θ) follows
// x1_ref and draws ŷ2. The integrator (tests/support) shares nothing with the library's plant.
#include <gtest/gtest.h>

#include <cmath>

#include "r2r/control/flat_controller.hpp"
#include "r2r/model/device.hpp"
#include "support/identifiable_model.hpp"

namespace r2r {
namespace {

using testing::integrate_identifiable;

TEST(FlatnessRoundTrip, ContinuousFeedforwardReproducesReferenceAndPredictedCurrent) {
  Timeline tl;
  FlatInversion inv(tl);
  FlatController fc(tl, SupplyLimits{});
  for (const Theta& th : {theta_of(Rho::nominal()), theta_of(device_rho(4, 0)), theta_of(device_rho(4, 1))}) {
    Profile p;
    ASSERT_TRUE(fc.compute(th, &p).ok());
    auto u = [&](double t) {
      FlatPoint fp;
      EXPECT_TRUE(inv.at(th, t, &fp));
      return fp.u;
    };
    std::vector<double> x1(800), y2(800);
    integrate_identifiable(th, tl, u, &x1, &y2);
    const double stroke = th(8) - th(9);  // H⁻¹
    for (int k = 0; k < 800; ++k) {
      const auto s = static_cast<std::size_t>(k);
      // 1e-6 of the stroke in x1 is 1 nm of gap; 1e-6 A of current.
      EXPECT_NEAR(x1[s], p.y1_hat[s], 1e-6 * stroke) << "sample " << k;
      EXPECT_NEAR(y2[s], p.y2_hat[s], 1e-6) << "sample " << k;
    }
  }
}

TEST(FlatnessRoundTrip, SampleHeldProfileWithMidpointEvaluationStaysClose) {
  // The driver holds u_k over [t_k, t_k+1): evaluated at the mid-interval it tracks to a few µm (§5).
  Timeline tl;
  FlatController fc(tl, SupplyLimits{});
  const Theta th = theta_of(Rho::nominal());
  Profile p;
  ASSERT_TRUE(fc.compute(th, &p).ok());
  std::vector<double> x1(800), y2(800);
  integrate_identifiable(th, tl, [&](double t) { return p.u[std::min<std::size_t>(799, static_cast<std::size_t>(t * tl.f_s + 1e-9))]; }, &x1, &y2);
  double worst = 0;
  for (std::size_t k = 0; k < 800; ++k) worst = std::max(worst, std::abs(x1[k] - p.y1_hat[k]));
  const double gap_error = worst / (th(8) - th(9)) * 1.0e-3;  // x1 spans the 1 mm stroke, so this is in m
  EXPECT_LT(gap_error, 5e-6);
}

}  // namespace
}  // namespace r2r
