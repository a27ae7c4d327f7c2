// Flux actuation (docs/model.md "Flux actuation"): the driver's flux loop on its own, and in the simulated relay.
// The loop against the arithmetic it claims (the coil equation integrated exactly for a current linear in time,
// the anti-windup, the measured voltage of a lagged and clipped output); the plant in flux actuation against
// voltage actuation (no gains: the same bits; inside the model: the same landing), against the physics it is
// meant to fix (eddy currents of §11.1), against its design (the step response) and against its known weakness
// (an R̂ error drifts λ̂ by (R̂ − R) ∫ i dt).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/model/device.hpp"
#include "support/operation.hpp"

namespace r2r {
namespace {

constexpr double kH = 1e-5;  // the default sample period, s

// ---- the stage alone -----------------------------------------------------------------------------------------

TEST(FluxLoopStage, WithoutGainsTheCommandIsTheFeedforward) {
  FluxLoopOptions o;
  o.kp = o.ki = 0.0;
  FluxLoop loop(o, SupplyLimits{}, kH);
  loop.reset(50.0);
  for (int k = 0; k < 200; ++k) {
    const double u_ff = 40.0 * std::sin(0.1 * k) - 3.0, x3 = 0.02 * std::cos(0.07 * k);
    const double u = loop.command(u_ff, x3);
    EXPECT_EQ(std::memcmp(&u, &u_ff, sizeof u), 0) << "sample " << k;
    loop.advance(u, 0.1 * std::sin(0.03 * k));
  }
  EXPECT_EQ(loop.clipped(), 0);
}

// For a current linear in time the trapezoid is exact and so is the extrapolation of the interval in progress:
// from the second sample on, λ̂_k must equal ∫_0^{t_k} (v − R̂ i) dt to rounding, whatever the voltages were.
// (λ̂_0 = 0: the coil starts at rest; λ̂_1 holds i_0 over the first interval, the only sample there is.)
TEST(FluxLoopStage, IntegratesTheCoilEquationExactlyForALinearCurrent) {
  FluxLoop loop(FluxLoopOptions{}, SupplyLimits{}, kH);
  const double R = 47.0, i0 = 0.01, slope = 35.0;  // Ω, A, A/s
  loop.reset(R);
  double integral_v = 0.0;
  for (int k = 0; k < 800; ++k) {
    const double t = k * kH;
    const double exact = integral_v - R * (i0 * t + 0.5 * slope * t * t);
    const double expected = k == 0 ? 0.0 : k == 1 ? integral_v - R * i0 * kH : exact;
    ASSERT_NEAR(loop.lambda_hat(), expected, 1e-15) << "sample " << k;
    const double v = 5.0 + 3.0 * std::sin(0.05 * k);
    loop.advance(v, i0 + slope * t);
    integral_v += v * kH;
  }
}

TEST(FluxLoopStage, TheIntegralHoldsWhileTheOutputIsBeyondARail) {
  FluxLoopOptions o;
  o.kp = 1e4, o.ki = 1e7;
  FluxLoop loop(o, SupplyLimits{-48.0, 48.0}, kH);
  loop.reset(50.0);
  // A reference far above λ̂ = 0 asks for more than the rail: clipped, and the integral must not grow.
  EXPECT_EQ(loop.command(10.0, 0.01), 48.0);  // 10 + 1e4 · 0.01 = 110 V
  EXPECT_EQ(loop.integral(), 0.0);
  EXPECT_EQ(loop.command(10.0, 0.01), 48.0);
  EXPECT_EQ(loop.integral(), 0.0);
  EXPECT_EQ(loop.clipped(), 2);
  // An error that pulls back from the rail integrates at once.
  const double u = loop.command(10.0, -1e-3);
  EXPECT_DOUBLE_EQ(loop.integral(), -1e-3 * kH);
  EXPECT_DOUBLE_EQ(u, 10.0 - 10.0 + 1e7 * (-1e-3 * kH));
  // Within the rails the integral integrates.
  loop.command(0.0, 1e-4);
  EXPECT_DOUBLE_EQ(loop.integral(), -1e-3 * kH + 1e-4 * kH);
}

// The measured voltage over a sample is the integral of the lagged, clipped output, checked against a composite
// Simpson rule on AppliedVoltage::at itself (10⁵ panels).
TEST(FluxLoopStage, TheMeasuredVoltageIsTheMeanOfTheAppliedVoltage) {
  const SupplyLimits rails{-48.0, 48.0};
  DriverOptions d;
  d.lag = 5e-6;
  d.gain = 1.2;  // so that the target lies beyond the rail
  for (const double cmd : {30.0, 45.0, -45.0, 0.0, 44.0}) {
    for (const double state : {0.0, 47.9, -20.0, 60.0}) {
      AppliedVoltage a;
      a.target = d.gain * cmd;
      a.offset = state - a.target;
      a.t0 = 1e-3;
      a.inv_tau = 1.0 / d.lag;
      a.u_min = rails.u_min, a.u_max = rails.u_max;
      const int panels = 100000;
      double simpson = a.at(a.t0) + a.at(a.t0 + kH);
      for (int j = 1; j < panels; ++j) simpson += (j % 2 ? 4.0 : 2.0) * a.at(a.t0 + j * kH / panels);
      simpson *= kH / panels / 3.0 / kH;
      EXPECT_NEAR(interval_mean(a, a.t0, kH), simpson, 1e-9 * 48.0) << "command " << cmd << ", lag state " << state;
    }
  }
  EXPECT_EQ(interval_mean(AppliedVoltage::constant(12.5), 0.0, kH), 12.5);
}

TEST(FluxLoopStage, RefusesGainsTheDiscreteLoopCannotFollow) {
  EXPECT_EQ(FluxLoopOptions{}.validate(kH), "");
  FluxLoopOptions o;
  o.kp = 1.5e5;  // K_p h = 1.5: the error would change sign every sample
  EXPECT_NE(o.validate(kH).find("kp: K_p / f_s must be at most 1"), std::string::npos) << o.validate(kH);
  o = FluxLoopOptions{};
  o.kp = 2.5e4;
  o.ki = 3.9e10;  // h² K_i = 3.9 > 4 − 2 · 0.25
  EXPECT_NE(o.validate(kH).find("ki: K_i / f_s^2 must be below 4 - 2 K_p / f_s = 3.5"), std::string::npos)
      << o.validate(kH);
  o = FluxLoopOptions{};
  o.kp = -1.0;
  EXPECT_NE(o.validate(kH).find("kp:"), std::string::npos);
  o = FluxLoopOptions{};
  o.ki = std::nan("");
  EXPECT_NE(o.validate(kH).find("ki:"), std::string::npos);
}

// ---- the simulated relay in flux actuation -------------------------------------------------------------------

struct FluxRun {
  Profile profile;
  Capture capture;
  SimTrace trace;
  OperationMetrics metrics;
};

// One operation of θ̂ on `rho` in `actuation`, with the driver's R̂ = R_hat (0: θ̂7).
FluxRun run(const Rho& rho, const Theta& theta_hat, const SimOptions& so, Actuation actuation, double R_hat = 0.0) {
  FluxRun r;
  const Timeline tl;
  const FlatController fc(tl, SupplyLimits{});
  const Feasibility f = fc.compute(theta_hat, &r.profile);
  EXPECT_TRUE(f.ok()) << f.reason;
  SimulatedRelay plant(rho, tl, PullIn{}, so);
  const PlantFault fault =
      actuate(plant, actuation, r.profile, R_hat > 0.0 ? R_hat : theta_hat(7), 1, &r.capture);
  EXPECT_TRUE(fault.ok) << fault.reason;
  r.trace = plant.trace();
  r.metrics = compute_metrics(tl, rho, so.contact, r.profile, r.capture, r.trace);
  return r;
}

double uncontrolled_v_c(const Rho& rho, const SimOptions& so) {
  return testing::play(rho, std::vector<double>(800, 30.0), so).metrics.v_c;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

class FluxActuation : public ::testing::TestWithParam<Integrator> {};

// No feedback: the loop's command is the feedforward, so the plant must do exactly what voltage actuation does,
// on the plain plant of §2 and with effects (the two take different paths through the chain).
TEST_P(FluxActuation, WithoutGainsItIsVoltageActuationBitForBit) {
  const Rho rho = device_rho(1, 3);
  const Theta th = testing::true_theta(rho, Mapping::stops);
  for (const bool effects : {false, true}) {
    SimOptions so = testing::with_integrator(GetParam());
    so.flux_loop.kp = so.flux_loop.ki = 0.0;
    if (effects) {
      so.effects.dynamics.eddy_epsilon = 0.03;
      so.effects.driver.drop = 0.3;
      so.sensor.current_sigma = 1e-3;
    }
    const FluxRun v = run(rho, th, so, Actuation::voltage), f = run(rho, th, so, Actuation::flux);
    EXPECT_TRUE(same_bits(v.trace.z, f.trace.z)) << "effects " << effects;
    EXPECT_TRUE(same_bits(v.trace.i, f.trace.i)) << "effects " << effects;
    EXPECT_TRUE(same_bits(v.capture.i, f.capture.i)) << "effects " << effects;
    // The capture's voltage is what the coil received: the voltage run's applied voltage (the profile itself on
    // the plain plant; less the 0.3 V drop in the direction of the current with effects).
    EXPECT_TRUE(same_bits(v.trace.u, f.capture.u)) << "effects " << effects;
    EXPECT_EQ(same_bits(v.profile.u, f.capture.u), !effects) << "effects " << effects;
    if (!effects) {
      EXPECT_EQ(v.capture.R_hat, f.capture.R_hat);
    } else {
      // A flux driver forms R̂ with its measured output voltage: the 0.3 V drop no longer biases it (about
      // +2 % with the command of voltage actuation); the 1 mA noise averaged over 64 samples moves it < 0.1 Ω.
      EXPECT_GT(v.capture.R_hat - rho.R, 0.5);
      EXPECT_LT(std::fabs(f.capture.R_hat - rho.R), 0.1);
    }
    EXPECT_TRUE(v.capture.u.empty());
    EXPECT_TRUE(v.trace.lambda_hat.empty());
  }
}

// Inside the model with θ̂ = θ_true both modes land the armature on the reference, on five devices: NRMSE_z of
// each below 1.5e-4 and within 1e-4 of each other (0.01 % of the stroke; the plant of §2 gives 5.3e-5 in voltage
// actuation, the sample-and-hold of u_ff), v_c of each below 12 mm/s (2 % of the 30 V v_c). The loop
// keeps λ within 2 µWb of x3_ref (1e-4 of the flux), and never hits a rail.
TEST_P(FluxActuation, LandsLikeVoltageActuationInsideTheModel) {
  const SimOptions so = testing::with_integrator(GetParam());
  for (std::uint64_t i = 0; i < 5; ++i) {
    const Rho rho = device_rho(1, i);
    const Theta th = testing::true_theta(rho, Mapping::stops);
    const FluxRun v = run(rho, th, so, Actuation::voltage), f = run(rho, th, so, Actuation::flux);
    EXPECT_LT(v.metrics.nrmse_z, 1.5e-4) << "device " << i;
    EXPECT_LT(f.metrics.nrmse_z, 1.5e-4) << "device " << i;
    EXPECT_NEAR(f.metrics.nrmse_z, v.metrics.nrmse_z, 1e-4) << "device " << i;
    EXPECT_LT(v.metrics.v_c, 12e-3) << "device " << i;
    EXPECT_LT(f.metrics.v_c, 12e-3) << "device " << i;
    EXPECT_TRUE(f.metrics.closed_in_window);
    EXPECT_EQ(f.capture.clipped, 0);
    double worst = 0.0;
    for (std::size_t k = 0; k < f.trace.lambda.size(); ++k)
      worst = std::max(worst, std::fabs(f.trace.lambda[k] - f.profile.x3_ref[k]));
    EXPECT_LT(worst, 2e-6) << "device " << i;
    std::printf("device %llu: NRMSE_z voltage %.3g flux %.3g, v_c voltage %.3g flux %.3g mm/s, max |lambda - x3_ref| "
                "%.3g Wb\n",
                static_cast<unsigned long long>(i), v.metrics.nrmse_z, f.metrics.nrmse_z, v.metrics.v_c * 1e3,
                f.metrics.v_c * 1e3, worst);
  }
}

// §11.1: the coil equation u = R i + λ̇ holds with the terminal current whatever the eddy loop does, so λ̂ sees
// the flux and the loop holds it on x3_ref where voltage actuation lets it lag. Seed-1 device 0, `stops`,
// θ̂ = θ_true, ε = 0.05: voltage actuation lands late and hard (beyond the case study's ε = 0.02 figures, 0.68 ms,
// 11 %, 1.5 %); flux actuation cuts NRMSE_z by 5× and v_c by more than a third.
// What is left is λ̂'s sampling error, checked against its closed form: the sample i(t_k⁺) carries the eddy
// current's jump ε Δu_k/(R(1 + ε)) at every voltage step, which the trapezoid takes for the end of the interval
// before; the jumps telescope, so λ − λ̂_k = ε h (v_{k−1} − v_0) / (2 (1 + ε)) (v: the applied voltage), within
// 1 µWb (the extrapolated last interval and the trapezoid) — about 6 µWb of a 20 mWb flux, enough to move the
// armature.
TEST_P(FluxActuation, UnderEddyCurrentsTheArmatureFollowsTheReference) {
  const Rho rho = device_rho(1, 0);
  const Theta th = testing::true_theta(rho, Mapping::stops);
  SimOptions so = testing::with_integrator(GetParam());
  const double eps = 0.05;
  so.effects.dynamics.eddy_epsilon = eps;
  const double v_unc = uncontrolled_v_c(rho, so);
  const FluxRun v = run(rho, th, so, Actuation::voltage), f = run(rho, th, so, Actuation::flux);
  std::printf("eps 0.05: voltage t_c - t_ref %.3g ms, v_c/v_unc %.3g, NRMSE_z %.3g | flux t_c - t_ref %.3g ms, "
              "v_c/v_unc %.3g, NRMSE_z %.3g\n",
              v.metrics.t_c_error * 1e3, v.metrics.v_c / v_unc, v.metrics.nrmse_z, f.metrics.t_c_error * 1e3,
              f.metrics.v_c / v_unc, f.metrics.nrmse_z);
  EXPECT_GT(v.metrics.t_c_error, 0.68e-3);
  EXPECT_GT(v.metrics.v_c / v_unc, 0.11);
  EXPECT_GT(v.metrics.nrmse_z, 0.015);
  EXPECT_LT(f.metrics.nrmse_z, 0.2 * v.metrics.nrmse_z);
  EXPECT_LT(f.metrics.v_c, 0.6 * v.metrics.v_c);
  EXPECT_LT(f.metrics.t_c_error, v.metrics.t_c_error - 0.2e-3);
  EXPECT_EQ(f.capture.clipped, 0);

  const std::vector<double>& u = f.trace.u;  // applied at t_k⁺ (no driver effect: constant over the interval)
  double worst = 0.0, largest = 0.0;
  for (std::size_t k = 2; k < f.trace.lambda.size(); ++k) {
    const double predicted = eps * kH * (u[k - 1] - u[0]) / (2.0 * (1.0 + eps));
    const double measured = f.trace.lambda[k] - f.trace.lambda_hat[k];
    worst = std::max(worst, std::fabs(measured - predicted));
    largest = std::max(largest, std::fabs(predicted));
  }
  std::printf("lambda - lambda_hat: largest predicted %.3g Wb, worst deviation from the prediction %.3g Wb\n",
              largest, worst);
  EXPECT_GT(largest, 4e-6);
  EXPECT_LT(worst, 1e-6);
}

// The designed response: a step Δ of the reference on a held armature, with the feedforward of the new flux
// (R i_ss), must follow the linear loop of docs/model.md, e_{k+1} = (1 − h(K_p + a)) e_k − h² K_i Σ e with
// a = R ∂i/∂λ at the open stop: within 1 % of Δ sample by sample, for the default gains and for a PI. With the
// default (no integral) the error's decay over the first five samples gives the designed τ = −h / ln(1 − h K_p)
// (14.4 µs) within 2 % (a shortens it by h·a/(h K_p) ≈ 1.3 %).
TEST_P(FluxActuation, AStepOfTheFluxReferenceHasTheDesignedTimeConstant) {
  const Rho rho = Rho::nominal();
  const Timeline tl;
  const int n = tl.samples(), k_step = 100;
  const double delta = 0.5e-3;  // Wb: far below the 15.7 mWb that moves the armature; K_p Δ + u_ff stays below 48 V
  const double a = rho.R * (rho.R_g0 + rho.k_g * rho.z_max + rho.R_c0);  // R ∂i/∂λ at λ → 0, z = z_max, 1/s
  std::vector<double> u_ff(static_cast<std::size_t>(n), 0.0), x3(static_cast<std::size_t>(n), 0.0);
  for (int k = k_step; k < n; ++k) {
    x3[static_cast<std::size_t>(k)] = delta;
    u_ff[static_cast<std::size_t>(k)] =
        rho.R * delta * (rho.R_g0 + rho.k_g * rho.z_max + rho.R_c0 / (1.0 - delta / rho.lambda_sat));
  }
  FluxLoopOptions pi;
  pi.kp = 5.0e4, pi.ki = 4.0e7;
  for (const FluxLoopOptions& g : {FluxLoopOptions{}, pi}) {
    SimOptions so = testing::with_integrator(GetParam());
    so.flux_loop = g;
    SimulatedRelay plant(rho, tl, PullIn{}, so);
    Capture c;
    ASSERT_TRUE(plant.execute(FluxReference{u_ff, x3, rho.R}, 1, &c).ok);
    const SimTrace& tr = plant.trace();
    ASSERT_FALSE(tr.closed_in_window);
    for (double z : tr.z) ASSERT_EQ(z, rho.z_max);  // held open through the window: the armature never moved

    // The linear loop, sample by sample (the error e = Δ − λ after the step; the feedforward holds the balance).
    double e = delta, integral = 0.0, worst = 0.0;
    for (int k = k_step + 1; k < k_step + 80; ++k) {
      integral += kH * e;
      e = e - kH * (g.kp * e + g.ki * integral) - kH * a * e;
      worst = std::max(worst, std::fabs((delta - tr.lambda[static_cast<std::size_t>(k)]) - e));
    }
    EXPECT_LT(worst, 0.01 * delta) << "K_p " << g.kp << ", K_i " << g.ki;
    const double e5 = delta - tr.lambda[static_cast<std::size_t>(k_step + 5)];
    const double tau = -5.0 * kH / std::log(e5 / delta), designed = -kH / std::log(1.0 - kH * g.kp);
    std::printf("step, K_p %.3g, K_i %.3g: tau from 5 samples %.3g us (designed %.3g us); worst deviation from the "
                "linear loop %.3g of the step\n",
                g.kp, g.ki, tau * 1e6, designed * 1e6, worst / delta);
    if (g.ki == 0.0) {
      EXPECT_NEAR(tau, designed, 0.02 * designed);
    }
  }
}

// R̂ = 1.05 R: λ̂ integrates 5 % too much resistive drop, so λ − λ̂ = (R̂ − R) ∫ i dt (the true current's
// integral, trapezoid on the samples), within 1 % of that drift at the end of the window; the loop holds λ̂ on
// the reference, so the armature sees the drift as extra flux.
TEST_P(FluxActuation, AResistanceErrorDriftsTheFluxEstimateAsPredicted) {
  const Rho rho = device_rho(1, 0);
  const Theta th = testing::true_theta(rho, Mapping::stops);
  const SimOptions so = testing::with_integrator(GetParam());
  const FluxRun exact = run(rho, th, so, Actuation::flux, rho.R);
  const FluxRun off = run(rho, th, so, Actuation::flux, 1.05 * rho.R);
  const std::vector<double>& i = off.trace.i;
  double integral = 0.0, worst = 0.0, drift_end = 0.0;
  for (std::size_t k = 1; k < i.size(); ++k) {
    integral += 0.5 * kH * (i[k - 1] + i[k]);
    const double predicted = 0.05 * rho.R * integral;
    // The exact-R̂ run's λ − λ̂ (trapezoid and sampling terms) is the baseline of the same algorithm.
    const double base = exact.trace.lambda[k] - exact.trace.lambda_hat[k];
    const double measured = off.trace.lambda[k] - off.trace.lambda_hat[k] - base;
    worst = std::max(worst, std::fabs(measured - predicted));
    drift_end = predicted;
  }
  std::printf("R_hat +5 %%: drift at t_f %.4g Wb (%.3g %% of the hold flux), worst deviation from (R_hat - R) int i "
              "%.3g Wb\n",
              drift_end, 100.0 * drift_end / off.profile.x3_ref.back(), worst);
  EXPECT_GT(drift_end, 1e-3);  // a large drift: several % of the flux
  EXPECT_LT(worst, 0.01 * drift_end);
  // The flux follows λ̂'s reference plus the drift: the armature lands early.
  EXPECT_LT(off.metrics.t_near_error, exact.metrics.t_near_error - 50e-6);
}

TEST(FluxActuationInput, RefusesAReferenceItCannotPlay) {
  const Rho rho = Rho::nominal();
  SimulatedRelay plant(rho, Timeline{}, PullIn{}, SimOptions{});
  std::vector<double> u(800, 1.0), x3(800, 1e-3), short_x3(799, 1e-3);
  Capture c;
  EXPECT_FALSE(plant.execute(FluxReference{u, short_x3, 50.0}, 1, &c).ok);
  x3[400] = std::nan("");
  const PlantFault nan = plant.execute(FluxReference{u, x3, 50.0}, 1, &c);
  EXPECT_FALSE(nan.ok);
  EXPECT_NE(nan.reason.find("non-finite flux"), std::string::npos) << nan.reason;
  x3[400] = 1e-3;
  const PlantFault r = plant.execute(FluxReference{u, x3, 0.0}, 1, &c);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("R_hat"), std::string::npos) << r.reason;
  EXPECT_TRUE(plant.execute(FluxReference{u, x3, 50.0}, 1, &c).ok);
}

INSTANTIATE_TEST_SUITE_P(BothPlants, FluxActuation, ::testing::Values(Integrator::fast, Integrator::cvode),
                         [](const auto& info) { return std::string(to_string(info.param)); });

}  // namespace
}  // namespace r2r
