// The driver and current-sensor stages of §11.4–§11.5 and the eddy loop of §11.1, each against its closed form
// on a held armature under a constant command. With λ_sat far above the flux the current law is linear,
// i = λ R_tot (R_tot = R_g0 + k_g z_max + R_c0), so a voltage u gives the first-order response
// i(t) = (u/R)(1 − e^{−t/τ}), τ = 1/(R R_tot) ≈ 1.55 ms, and every stage adds a known factor or time constant.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "support/operation.hpp"

namespace r2r {
namespace {

constexpr double kU = 1.0;  // V: λ stays near 1.6 mWb, far below the ~16 mWb that would lift the armature

Rho linear_device() {
  Rho rho = Rho::nominal();
  rho.lambda_sat = 1e6;  // Wb: R_c0 / (1 − λ/λ_sat) = R_c0 to 2e-9 relative
  return rho;
}

double tau_coil(const Rho& rho) { return 1.0 / (rho.R * (rho.R_g0 + rho.k_g * rho.z_max + rho.R_c0)); }

// y' = (x − y)/τ2 driven by x' = (u − x)/τ1 from rest: the response of two first-order lags in cascade to a step.
double cascade(double t, double tau1, double tau2) {
  return 1.0 - (tau1 * std::exp(-t / tau1) - tau2 * std::exp(-t / tau2)) / (tau1 - tau2);
}

class HeldStages : public ::testing::TestWithParam<Integrator> {
 protected:
  testing::OperationResult play(const SimOptions& so, double u = kU) const {
    SimOptions o = so;
    o.integrator = GetParam();
    const Timeline tl;
    return testing::play(linear_device(), std::vector<double>(static_cast<std::size_t>(tl.samples()), u), o, tl);
  }
  // Absolute tolerance of a current against its closed form, A: the integrators' own error on a 20 mA
  // response. RK4 at 10 us: < 1e-11. CVODE: its absolute tolerance on the flux (rtol * 0.02 Wb = 2e-12 Wb per
  // step) over ~10 steps in each of the 800 re-initialised samples accumulates to ~1e-7 A at this small flux.
  double tol() const { return GetParam() == Integrator::fast ? 1e-11 : 1e-7; }
};

TEST_P(HeldStages, PlainCoilIsFirstOrder) {
  const auto r = play({});
  const double tau = tau_coil(linear_device());
  for (std::size_t k = 0; k < r.capture.i.size(); ++k) {
    const double t = k / 1e5;
    ASSERT_EQ(r.trace.z[k], 1e-3) << "the armature must stay held open";
    ASSERT_NEAR(r.capture.i[k], kU / 50.0 * (1.0 - std::exp(-t / tau)), tol()) << k;
  }
}

TEST_P(HeldStages, SensorGainAndOffset) {
  SimOptions so;
  so.effects.current_sensor.gain = 1.02;
  so.effects.current_sensor.offset = 3e-3;  // A
  const auto r = play(so);
  const double tau = tau_coil(linear_device());
  for (std::size_t k = 0; k < r.capture.i.size(); ++k) {
    const double t = k / 1e5;
    ASSERT_NEAR(r.capture.i[k], 1.02 * kU / 50.0 * (1.0 - std::exp(-t / tau)) + 3e-3, tol()) << k;
    ASSERT_NEAR(r.trace.i[k], kU / 50.0 * (1.0 - std::exp(-t / tau)), tol()) << "the true current is unchanged";
  }
}

TEST_P(HeldStages, SensorDelay) {
  SimOptions so;
  so.effects.current_sensor.delay = 3;
  so.effects.current_sensor.offset = -1e-3;
  const auto r = play(so);
  const double tau = tau_coil(linear_device());
  for (std::size_t k = 0; k < r.capture.i.size(); ++k) {
    const double t = (static_cast<double>(k) - 3.0) / 1e5;
    const double expected = k < 3 ? -1e-3 : kU / 50.0 * (1.0 - std::exp(-t / tau)) - 1e-3;
    ASSERT_NEAR(r.capture.i[k], expected, tol()) << k;
  }
}

TEST_P(HeldStages, SensorFilterIsASecondTimeConstant) {
  SimOptions so;
  so.effects.current_sensor.cutoff = 20e3;  // Hz: τ_f = 7.96 µs, close to the sample period
  const auto r = play(so);
  const double tau = tau_coil(linear_device());
  const double tau_f = 1.0 / (2.0 * M_PI * 20e3);
  double worst = 0.0;
  for (std::size_t k = 0; k < r.capture.i.size(); ++k) {
    const double t = k / 1e5;
    worst = std::max(worst, std::fabs(r.capture.i[k] - kU / 50.0 * cascade(t, tau, tau_f)));
  }
  // The filter sees the current as a straight line between samples: error ≈ h²/8 · i'' ≤ 1e-7 A here.
  EXPECT_LT(worst, 2e-7);
  // And it is a filter: early on, the reading lags the true current by about τ_f.
  EXPECT_LT(r.capture.i[2], r.trace.i[2] * 0.8);
}

TEST_P(HeldStages, DriverGainScalesTheResponse) {
  SimOptions so;
  so.effects.driver.gain = 0.98;
  const auto r = play(so);
  const double tau = tau_coil(linear_device());
  for (std::size_t k = 0; k < r.capture.i.size(); ++k)
    ASSERT_NEAR(r.capture.i[k], 0.98 * kU / 50.0 * (1.0 - std::exp(-(k / 1e5) / tau)), tol()) << k;
  EXPECT_EQ(r.trace.u[10], 0.98 * kU);
}

TEST_P(HeldStages, DriverDropFollowsTheCurrent) {
  SimOptions so;
  so.effects.driver.drop = 0.5;  // V
  const auto r = play(so);
  const double tau = tau_coil(linear_device());
  const double dt = 1e-5;
  // First interval: no current yet, no drop; afterwards the current is positive and u − 0.5 V is applied.
  const double i1 = kU / 50.0 * (1.0 - std::exp(-dt / tau));
  EXPECT_EQ(r.trace.u[0], kU);
  EXPECT_EQ(r.trace.u[1], kU - 0.5);
  for (std::size_t k = 1; k < r.capture.i.size(); ++k) {
    const double t = k * dt;
    const double i_ss = (kU - 0.5) / 50.0;
    ASSERT_NEAR(r.capture.i[k], i_ss + (i1 - i_ss) * std::exp(-(t - dt) / tau), tol()) << k;
  }
}

// The lag's exponential enters RK4 at the stage times: a 5 us lag inside a 10 us step is integrated with
// Simpson's weights (error ~3e-7 A right after the step at 1 substep), so the fast plant is checked at 4
// substeps too, where it must be as exact as elsewhere.
TEST_P(HeldStages, DriverLagIsASecondTimeConstant) {
  const double tau = tau_coil(linear_device());
  for (int substeps : {1, 4}) {
    if (GetParam() == Integrator::cvode && substeps > 1) continue;
    SimOptions so;
    so.effects.driver.lag = 5e-6;  // s
    so.substeps = substeps;
    const auto r = play(so);
    const double tol = GetParam() == Integrator::cvode ? 1e-7 : (substeps == 1 ? 5e-7 : 2e-9);
    double worst = 0.0;
    for (std::size_t k = 0; k < r.capture.i.size(); ++k)
      worst = std::max(worst, std::fabs(r.capture.i[k] - kU / 50.0 * cascade(k / 1e5, tau, 5e-6)));
    EXPECT_LT(worst, tol) << substeps << " substeps";
    EXPECT_NEAR(r.trace.u[1], kU * (1.0 - std::exp(-1e-5 / 5e-6)), 1e-15);
    // Without the lag the current at t_1 would be 1.3e-4 A; the lag holds it back by ~40 %.
    EXPECT_LT(r.capture.i[1], 0.7 * kU / 50.0 * (1.0 - std::exp(-1e-5 / tau)));
  }
}

TEST_P(HeldStages, DriverClipsToTheSupplyAfterItsGain) {
  SimOptions so;
  so.effects.driver.gain = 1.5;
  so.supply.u_max = 1.2;  // V: 1.5 × 1 V is clipped to 1.2 V
  const auto r = play(so);
  const double tau = tau_coil(linear_device());
  for (std::size_t k = 0; k < r.capture.i.size(); ++k)
    ASSERT_NEAR(r.capture.i[k], 1.2 / 50.0 * (1.0 - std::exp(-(k / 1e5) / tau)), tol()) << k;
}

TEST_P(HeldStages, EddyLoopSlowsTheFluxAndStepsTheCurrent) {
  // λ̇ = (u − R i_m)/(1 + ε), i = i_m + ε λ̇/R: i(t) = (u/R)(1 − e^{−t/τ_ε}/(1 + ε)), τ_ε = (1 + ε) τ.
  SimOptions so;
  so.effects.dynamics.eddy_epsilon = 0.05;
  const auto r = play(so);
  const double tau_e = 1.05 * tau_coil(linear_device());
  for (std::size_t k = 0; k < r.capture.i.size(); ++k)
    ASSERT_NEAR(r.capture.i[k], kU / 50.0 * (1.0 - std::exp(-(k / 1e5) / tau_e) / 1.05), tol()) << k;
}

INSTANTIATE_TEST_SUITE_P(BothPlants, HeldStages, ::testing::Values(Integrator::fast, Integrator::cvode),
                         [](const auto& info) { return std::string(to_string(info.param)); });

}  // namespace
}  // namespace r2r
