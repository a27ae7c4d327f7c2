// Two integrators agreeing (§2): the library's CVODE reference and its RK4 workhorse against each other and
// against the independent test integrator of tests/support, on random devices and random feasible θ̂; and the
// physical and identifiable representations drawing the same current for the same input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "r2r/model/device.hpp"
#include "r2r/model/noise.hpp"
#include "support/identifiable_model.hpp"
#include "support/operation.hpp"
#include "support/reference_relay.hpp"

namespace r2r {
namespace {

// A feasible θ̂ within ±3 % of the device's own (paper mapping), drawn reproducibly.
Theta random_theta_hat(const Rho& rho, std::uint64_t key) {
  NoiseStream s(99, key, 0);
  Theta th = testing::true_theta(rho, Mapping::paper);
  for (int j = 1; j <= 6; ++j) th(j) *= 1.0 + 0.06 * (s.uniform() - 0.5);
  return th;
}

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (std::size_t k = 0; k < a.size(); ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

struct Case {
  Rho rho;
  Theta theta_hat;
};

std::vector<Case> cases(std::uint64_t n = 6) {
  std::vector<Case> c;
  for (std::uint64_t i = 0; i < n; ++i) {
    const Rho rho = device_rho(11, i);
    c.push_back({rho, random_theta_hat(rho, i)});
  }
  return c;
}

TEST(IntegratorAgreement, CvodeAgreesWithTheIndependentReference) {
  Timeline tl;
  for (const Case& c : cases()) {
    const auto lib = testing::operate(c.rho, c.theta_hat, testing::with_integrator(Integrator::cvode));
    testing::ReferenceRelay ref(c.rho, tl);
    const auto r = ref.run(lib.profile.u);
    ASSERT_EQ(r.impact_v.empty(), lib.trace.impacts.empty());
    double ref_vc = 0;
    for (double v : r.impact_v) ref_vc = std::max(ref_vc, v);
    EXPECT_NEAR(lib.metrics.v_c, ref_vc, 1e-4 * ref_vc + 1e-5);            // m/s
    EXPECT_NEAR(lib.trace.t_near, r.t_near, 0.1e-6);                        // s
    EXPECT_NEAR(lib.trace.impacts.front().t, r.impact_t.front(), 0.1e-6);  // s
    EXPECT_EQ(lib.trace.closed_in_window, r.closed_in_window);
    EXPECT_EQ(lib.trace.take_offs.size(), r.take_offs.size());
    EXPECT_LT(max_abs_diff(lib.trace.i, r.i), 1e-6);                        // A
    EXPECT_LT(max_abs_diff(lib.trace.z, r.z), 1e-9);                        // m
  }
}

TEST(IntegratorAgreement, FastAgreesWithCvode) {
  // docs/model.md quotes this agreement of the default RK4 (one 10 µs step per sample) with CVODE on 30 random
  // devices and θ̂: the test checks those figures on the same 30, each bound the quoted worst case rounded up.
  double di = 0, dv = 0, dt = 0;
  for (const Case& c : cases(30)) {
    const auto cv = testing::operate(c.rho, c.theta_hat, testing::with_integrator(Integrator::cvode));
    const auto fa = testing::operate(c.rho, c.theta_hat, testing::with_integrator(Integrator::fast));
    EXPECT_EQ(fa.metrics.closed_in_window, cv.metrics.closed_in_window);
    EXPECT_EQ(fa.metrics.bounces, cv.metrics.bounces);
    EXPECT_NEAR(fa.metrics.J, cv.metrics.J, 1e-3 * cv.metrics.J + 1e-14);  // A²·s
    EXPECT_NEAR(fa.metrics.nrmse_z, cv.metrics.nrmse_z, 1e-6);
    di = std::max(di, max_abs_diff(fa.trace.i, cv.trace.i));                                     // A
    dv = std::max(dv, std::abs(fa.metrics.v_c - cv.metrics.v_c) / cv.metrics.v_c);              // relative
    dt = std::max({dt, std::abs(fa.trace.t_near - cv.trace.t_near), std::abs(fa.metrics.t_c - cv.metrics.t_c),
                   std::abs(fa.trace.impacts.front().t - cv.trace.impacts.front().t)});          // s
  }
  std::printf("[ info ] RK4 vs CVODE on 30 devices: current %.3g A, v_c %.3g relative, times %.3g s\n", di, dv, dt);
  EXPECT_LT(di, 8e-7);  // A: "7.6e-7 A in the current"
  EXPECT_LT(dv, 5e-6);  // "4e-6 relative in v_c"
  EXPECT_LT(dt, 4e-9);  // s: "3 ns in t_c, t_near"
}

TEST(IntegratorAgreement, PhysicalAndIdentifiableModelsDrawTheSameCurrent) {
  Timeline tl;
  for (const Case& c : cases()) {
    const auto lib = testing::operate(c.rho, c.theta_hat, testing::with_integrator(Integrator::cvode));
    // The identifiable model of the same device (θ = φ(ρ) with the device's own stops) under the same samples.
    const Theta th = theta_of(c.rho);
    std::vector<double> x1(800), y2(800);
    const auto& u = lib.profile.u;
    testing::integrate_identifiable(th, tl, [&](double t) {
      return u[std::min<std::size_t>(u.size() - 1, static_cast<std::size_t>(t * tl.f_s + 1e-9))];
    }, &x1, &y2);
    EXPECT_LT(max_abs_diff(lib.trace.i, y2), 2e-5);  // A; the test integrator's stops are first order in time
    for (std::size_t k = 0; k < 800; ++k)
      ASSERT_NEAR(lib.trace.z[k], (x1[k] - th(9)) / c.rho.k_g + c.rho.z_min, 5e-8) << "sample " << k;  // m
  }
}

}  // namespace
}  // namespace r2r
