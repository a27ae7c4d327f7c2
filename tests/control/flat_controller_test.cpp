// The feedforward profile, the predicted current and its analytic sensitivity (§3, §5).
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>

#include "r2r/control/flat_controller.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/relay_batch.hpp"

namespace r2r {
namespace {

const Theta kNominal = theta_of(Rho::nominal());

TEST(FlatController, NominalProfileSpansTheSpecRangeWithoutClippingOrNaN) {
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile p;
  ASSERT_TRUE(fc.compute(kNominal, &p).ok());
  ASSERT_EQ(p.size(), 800);
  EXPECT_EQ(p.clipped, 0);
  double lo = 1e9, hi = -1e9;
  for (int k = 0; k < p.size(); ++k) {
    const auto s = static_cast<std::size_t>(k);
    ASSERT_TRUE(std::isfinite(p.u[s]) && std::isfinite(p.y2_hat[s]) && std::isfinite(p.y1_hat[s]));
    lo = std::min(lo, p.u[s]), hi = std::max(hi, p.u[s]);
  }
  // §5: "at θ̂ = θ_nom the profile spans about [−2, 24] V".
  EXPECT_GT(lo, -3.0);
  EXPECT_LT(lo, -1.0);
  EXPECT_GT(hi, 22.0);
  EXPECT_LT(hi, 25.0);
  EXPECT_DOUBLE_EQ(p.y1_hat.front(), kNominal(8));
  EXPECT_DOUBLE_EQ(p.y1_hat.back(), kNominal(9));
}

TEST(FlatController, HoldEndsAtTheMarginOverTheClosedBalance) {
  Timeline tl;
  FlatInversion inv(tl);
  FlatPoint end, at_ref;
  ASSERT_TRUE(inv.at(kNominal, tl.t_f - 1e-6, &end));
  ASSERT_TRUE(inv.at(kNominal, tl.t_ref(), &at_ref));
  EXPECT_NEAR(end.x3 / at_ref.x3, 1.0 + tl.margin, 1e-12);
  // Balance flux at the closed stop from the physics: ½ k_g λ² = k_s (z_s − z_min).
  const Rho r = Rho::nominal();
  EXPECT_NEAR(at_ref.x3, std::sqrt(2 * r.k_s * (r.z_s - r.z_min) / r.k_g), 1e-12);
  EXPECT_NEAR(end.x3_dot, 0.0, 1e-9);  // flux is constant after the ramp: u = R ŷ2
  EXPECT_NEAR(end.u, kNominal(7) * end.y2, 1e-9);
}

TEST(FlatController, VoltageAndFluxContinuousAtEveryPhaseBoundary) {
  Timeline tl;
  FlatInversion inv(tl);
  for (const Theta& th : {kNominal, theta_of(device_rho(1, 2)), theta_of(device_rho(1, 9))}) {
    for (double tb : {tl.t_p, tl.t_ref(), tl.t_ref() + tl.margin_ramp}) {
      FlatPoint a, b;
      const double eps = 1e-9;  // s
      ASSERT_TRUE(inv.at(th, tb - eps, &a));
      ASSERT_TRUE(inv.at(th, tb + eps, &b));
      EXPECT_NEAR(a.u, b.u, 1e-4) << "u jumps at t = " << tb;      // V; |du/dt| ~ 1e4 V/s gives ~1e-5 V
      EXPECT_NEAR(a.x3, b.x3, 1e-10) << "x3 jumps at t = " << tb;  // Wb
      EXPECT_NEAR(a.y2, b.y2, 1e-8) << "y2 jumps at t = " << tb;   // A
    }
  }
}

TEST(FlatController, SupplyClippingIsCountedAndPredictionStaysUnclipped) {
  SupplyLimits narrow;
  narrow.u_min = -1.0;
  narrow.u_max = 10.0;
  FlatController fc(Timeline{}, narrow), wide(Timeline{}, SupplyLimits{});
  Profile p, q;
  ASSERT_TRUE(fc.compute(kNominal, &p).ok());
  ASSERT_TRUE(wide.compute(kNominal, &q).ok());
  int expected = 0;
  for (int k = 0; k < p.size(); ++k) {
    const auto s = static_cast<std::size_t>(k);
    EXPECT_GE(p.u[s], -1.0);
    EXPECT_LE(p.u[s], 10.0);
    expected += (q.u_ff[s] < -1.0 || q.u_ff[s] > 10.0);
    EXPECT_EQ(p.y2_hat[s], q.y2_hat[s]);
    EXPECT_EQ(p.u_ff[s], q.u_ff[s]);
  }
  EXPECT_GT(expected, 0);
  EXPECT_EQ(p.clipped, expected);
}

// compute() evaluates the instants of a phase in vectors (and a phase's odd last instant alone); every sample must
// carry the bits of FlatInversion::at at that instant, for any θ̂, timeline and supply, and an infeasible θ̂ must
// be reported at the first instant where at() fails, with at()'s reason. θ̂ from the devices' own θ, scattered
// ±35 % (some infeasible), the stops of the `stops` mapping moved, the extended model's θ10, θ5 = 0; timelines
// whose phases begin and end at odd and even samples; a narrow supply that clips.
TEST(FlatController, EveryInstantHasTheBitsOfTheInversionAtThatInstant) {
  auto bits = [](double x) { return std::bit_cast<std::uint64_t>(x); };
  Timeline odd;
  odd.f_s = 37.0e3;  // 296 samples: pre-flux [0, 74), motion [74, 241), hold [241, 296)
  odd.t_p = 2.03e-3;
  Timeline ramp;
  ramp.margin_ramp = 0.7e-3;
  ramp.margin = 0.35;
  SupplyLimits narrow;
  narrow.u_min = -1.5;
  narrow.u_max = 14.0;
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> scatter(0.65, 1.35);
  int feasible = 0, infeasible = 0, clipped = 0, eddy = 0;
  int failed_in[3] = {0, 0, 0};
  const bool avx2 = RelayBatch::available(RelayBatch::Simd::avx2);
  int compared = 0;  // feasible θ̂ evaluated in both widths
  for (const Timeline& tl : {Timeline{}, odd, ramp}) {
    const FlatController fc(tl, narrow);
    const FlatInversion inv(tl);
    for (int d = 0; d < 60; ++d) {
      Theta th = theta_of(device_rho(7, static_cast<std::uint64_t>(d)));
      if (d % 3 != 0)
        for (int j = 1; j <= 7; ++j) th(j) *= scatter(rng);
      if (d % 4 == 1) th(8) *= scatter(rng), th(9) *= scatter(rng);  // the stops mapping adapts θ8, θ9
      if (d % 5 == 2) th(Theta::kEddy) = 0.02 * scatter(rng) / th(7), ++eddy;
      if (d == 11) th(5) = 0.0;
      // The SSE2 evaluation (2 doubles a vector) is checked against at() below; the AVX2 one (4 doubles), where
      // the CPU has it, must give its bits, its clipped count and its answer on infeasible θ̂.
      Profile p;
      const Feasibility f = fc.compute(th, &p, 2);
      if (avx2) {
        Profile p4;
        const Feasibility f4 = fc.compute(th, &p4, 4);
        ASSERT_EQ(f4.ok(), f.ok()) << "theta " << d;
        EXPECT_EQ(f4.sample, f.sample);
        EXPECT_EQ(f4.reason, f.reason);
        if (f.ok()) {
          for (const auto member : {&Profile::u, &Profile::u_ff, &Profile::y1_hat, &Profile::y2_hat, &Profile::x3_ref})
            for (std::size_t k = 0; k < (p.*member).size(); ++k)
              ASSERT_EQ(bits((p4.*member)[k]), bits((p.*member)[k])) << "theta " << d << " sample " << k;
          EXPECT_EQ(p4.clipped, p.clipped);
          ++compared;
        }
      }
      // What at() says, instant by instant, and where it first fails.
      Feasibility expected;
      int clipped_here = 0;
      std::string why;
      for (int k = 0; k < tl.samples() && expected.ok(); ++k) {
        const auto s = static_cast<std::size_t>(k);
        FlatPoint a, m;
        for (const double t : {tl.t(k), tl.t(k) + 0.5 * tl.dt()}) {
          FlatPoint& pt = t == tl.t(k) ? a : m;
          if (!inv.at(th, t, &pt, &why)) {
            expected.feasible = false, expected.sample = k, expected.t = t;
            expected.reason = "sample " + std::to_string(k) + " (" + to_string(pt.phase) + "): " + why;
            ++failed_in[static_cast<int>(pt.phase)];
            break;
          }
        }
        if (!expected.ok() || !f.ok()) continue;
        ASSERT_EQ(bits(p.y1_hat[s]), bits(a.x1)) << "theta " << d << " sample " << k;
        ASSERT_EQ(bits(p.y2_hat[s]), bits(a.y2)) << "theta " << d << " sample " << k;
        ASSERT_EQ(bits(p.x3_ref[s]), bits(a.x3)) << "theta " << d << " sample " << k;
        ASSERT_EQ(bits(p.u_ff[s]), bits(m.u)) << "theta " << d << " sample " << k;
        ASSERT_EQ(bits(p.u[s]), bits(std::clamp(m.u, narrow.u_min, narrow.u_max))) << "theta " << d << " sample " << k;
        clipped_here += p.u[s] != p.u_ff[s];
      }
      ASSERT_EQ(f.ok(), expected.ok()) << "theta " << d << ": " << f.reason << " / " << expected.reason;
      if (f.ok()) {
        ++feasible;
        EXPECT_EQ(p.clipped, clipped_here);
        clipped += clipped_here > 0;
      } else {
        ++infeasible;
        EXPECT_EQ(f.sample, expected.sample);
        EXPECT_EQ(bits(f.t), bits(expected.t));
        EXPECT_EQ(f.reason, expected.reason);
      }
    }
  }
  // Every path was taken: feasible and infeasible θ̂, failures in each phase, clipped profiles, the eddy loop.
  EXPECT_GT(feasible, 60);
  EXPECT_GT(infeasible, 5);
  EXPECT_GT(clipped, 10);
  EXPECT_GT(eddy, 10);
  for (int ph = 0; ph < 3; ++ph) EXPECT_GT(failed_in[ph], 0) << to_string(static_cast<Phase>(ph));
  if (!avx2) GTEST_SKIP() << "this CPU has no AVX2: only the SSE2 evaluation was checked";
  EXPECT_EQ(compared, feasible);
}

TEST(FlatController, InfeasibleThetaNamesTheSampleAndTheReason) {
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile p;
  Theta weak = kNominal;
  weak(3) = -0.5 * weak(1) * weak(8);  // −θ1 x1_open − θ3 < 0: the spring would pull the armature closed
  Feasibility f = fc.compute(weak, &p);
  EXPECT_FALSE(f.ok());
  EXPECT_GE(f.sample, 0);
  EXPECT_NE(f.reason.find("radicand"), std::string::npos) << f.reason;
  EXPECT_NE(f.reason.find("sample " + std::to_string(f.sample)), std::string::npos) << f.reason;

  Theta saturating = kNominal;
  saturating(6) *= 0.75;  // the held-closed flux (1.2 × 0.0161 Wb) now exceeds θ6 = 0.0172 Wb
  f = fc.compute(saturating, &p);
  EXPECT_FALSE(f.ok());
  EXPECT_NE(f.reason.find("saturation"), std::string::npos) << f.reason;
  EXPECT_EQ(f.sample > 0, true);

  Theta nan = kNominal;
  nan(2) = std::nan("");
  f = fc.compute(nan, &p);
  EXPECT_FALSE(f.ok());
  EXPECT_NE(f.reason.find("theta2"), std::string::npos) << f.reason;
}

TEST(FlatController, AnalyticSensitivityAgreesWithCentralDifferences) {
  FlatController fc(Timeline{}, SupplyLimits{});
  // θ10 = 0 (§3) and the extended model with an eddy loop of ε = θ10 R = 0.05 (§11).
  Theta eddy = theta_of(device_rho(2, 5));
  eddy(10) = 0.05 / eddy(7);
  for (const Theta& th0 : {kNominal, theta_of(device_rho(2, 5)), eddy}) {
    Eigen::MatrixXd S;
    ASSERT_TRUE(fc.sensitivity(th0, &S).ok());
    ASSERT_EQ(S.cols(), 10);
    for (int j = 1; j <= Theta::kSize; ++j) {
      // Relative step; θ10 may be 0: a step of 2e-5 of its search unit (S).
      const double h = j == 10 ? 2e-5 * defaults::kTheta10Scale : 2e-5 * std::abs(th0(j));
      Theta p = th0, m = th0;
      p(j) += h;
      m(j) -= h;
      // A negative θ10 is infeasible: at θ10 = 0 difference over [0, 2h] instead. î is affine in θ10
      // (î = ŷ2 + θ10 ẋ3), so that difference is its derivative at 0 up to round-off.
      if (j == 10 && th0(10) == 0.0) {
        p(j) += h;
        m(j) = 0.0;
      }
      Profile yp, ym;
      ASSERT_TRUE(fc.compute(p, &yp).ok());
      ASSERT_TRUE(fc.compute(m, &ym).ok());
      const double scale = S.col(j - 1).cwiseAbs().maxCoeff();
      for (int k = 0; k < S.rows(); ++k) {
        const double fd = (yp.y2_hat[static_cast<std::size_t>(k)] - ym.y2_hat[static_cast<std::size_t>(k)]) / (2 * h);
        // Central differences: truncation O(h²) ≈ 1e-9 relative, round-off ≈ 1e-16 · |ŷ2| / h.
        ASSERT_NEAR(S(k, j - 1), fd, 1e-6 * scale + 1e-15 / h) << "theta" << j << " sample " << k;
      }
      if (j == 7) {
        EXPECT_EQ(scale, 0.0);  // R does not enter the predicted current
      } else {
        EXPECT_GT(scale, 0.0);
      }
    }
  }
}

}  // namespace
}  // namespace r2r
