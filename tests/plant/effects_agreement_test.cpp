// The effects inside an operation (eddy loop, gap curvature, driver gain, drop and lag) in both of libr2r's
// plants against the independent reference of tests/support, written from the case study's equations, on
// random devices and θ̂: the same physics, three ways.
#include <gtest/gtest.h>

#include <cmath>

#include "r2r/model/device.hpp"
#include "r2r/model/noise.hpp"
#include "support/operation.hpp"
#include "support/reference_relay.hpp"

namespace r2r {
namespace {

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (std::size_t k = 0; k < a.size(); ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

struct Case {
  const char* name;
  testing::ReferenceEffects fx;
};

SimOptions options_of(const testing::ReferenceEffects& fx, Integrator integrator) {
  SimOptions so = testing::with_integrator(integrator);
  so.effects.dynamics.eddy_epsilon = fx.epsilon;
  so.effects.dynamics.gap_kappa = fx.kappa;
  so.effects.driver.gain = fx.gain;
  so.effects.driver.drop = fx.drop;
  so.effects.driver.lag = fx.lag;
  if (integrator == Integrator::fast && fx.lag > 0) so.substeps = 4;  // the lag inside a step: docs/model.md
  return so;
}

class EffectsAgreement : public ::testing::TestWithParam<Integrator> {};

TEST_P(EffectsAgreement, BothPlantsAgreeWithTheIndependentReference) {
  testing::ReferenceEffects eddy, gap, driver, all;
  eddy.epsilon = 0.05;
  gap.kappa = 0.05;
  driver.gain = 0.98, driver.drop = 0.3, driver.lag = 3e-6;
  all = driver;
  all.epsilon = 0.03, all.kappa = 0.02;
  const Timeline tl;
  for (const Case& c : {Case{"eddy", eddy}, Case{"gap", gap}, Case{"driver", driver}, Case{"all", all}}) {
    for (std::uint64_t d = 0; d < 2; ++d) {
      const Rho rho = device_rho(11, d);
      NoiseStream s(98, d, 0);
      Theta th = testing::true_theta(rho, Mapping::stops);
      for (int j = 1; j <= 6; ++j) th(j) *= 1.0 + 0.04 * (s.uniform() - 0.5);
      const auto lib = testing::operate(rho, th, options_of(c.fx, GetParam()));
      testing::ReferenceRelay ref(rho, tl, 0.0, 100, c.fx);
      const auto r = ref.run(lib.profile.u);
      ASSERT_FALSE(r.impact_v.empty()) << c.name;
      ASSERT_FALSE(lib.trace.impacts.empty()) << c.name;
      double ref_vc = 0;
      for (double v : r.impact_v) ref_vc = std::max(ref_vc, v);
      const std::string what = std::string(c.name) + " device " + std::to_string(d);
      EXPECT_NEAR(lib.metrics.v_c, ref_vc, 2e-3 * ref_vc + 1e-5) << what;             // m/s
      EXPECT_NEAR(lib.trace.impacts.front().t, r.impact_t.front(), 0.3e-6) << what;  // s
      EXPECT_EQ(lib.trace.closed_in_window, r.closed_in_window) << what;
      EXPECT_LT(max_abs_diff(lib.trace.i, r.i), 1e-5) << what;                        // A
      // m: RK4 at one step per sample carries ~1e-8 m near the landing (the plant of §2 alike)
      EXPECT_LT(max_abs_diff(lib.trace.z, r.z), GetParam() == Integrator::fast ? 5e-8 : 1e-8) << what;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(BothPlants, EffectsAgreement, ::testing::Values(Integrator::fast, Integrator::cvode),
                         [](const auto& info) { return std::string(to_string(info.param)); });

}  // namespace
}  // namespace r2r
