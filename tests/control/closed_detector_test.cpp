// The `closed` detector of a driver without a position sensor (control/closed_detector.hpp), checked against
// the simulated relay's truth: over random devices, profiles that leave the armature anywhere in its stroke at
// t_f, and the plant effects a driver lives with (eddy currents, sensor gain and offset, noise + ADC, a wrong R̂).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "r2r/control/closed_detector.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

PullIn no_pull_in() {
  PullIn p;
  p.max_duration = 0.0;  // the window only: the truth is the state at t_f
  return p;
}

// The gap as a fraction of the stroke over the detector's tail samples: the truth it estimates.
struct Truth {
  double gap = 0.0;
};

struct Reading {
  Truth truth;
  ClosedDetection d;
};

// Plays θ_true's flat profile scaled by `gain` (1: lands on time; < 1: late, half-way or never) on `rho` and
// reads it with R̂ the plant's own measurement after the hold (the same sensor), off by `R_hat_error`.
Reading read(const Rho& rho, const SimOptions& options, double gain, double R_hat_error = 0.0) {
  const Timeline tl;
  const Theta theta = theta_of(rho);
  FlatController fc(tl, SupplyLimits{});
  Profile profile;
  EXPECT_TRUE(fc.compute(theta, &profile).ok());
  std::vector<double> u = profile.u;
  for (double& x : u) x *= gain;
  SimulatedRelay plant(rho, tl, no_pull_in(), options);
  Capture c;
  EXPECT_TRUE(plant.execute(u, 1, &c).ok);
  Reading r;
  const ClosedDetectorOptions o;
  const std::vector<double>& z = plant.trace().z;
  for (std::size_t k = z.size() - static_cast<std::size_t>(o.tail); k < z.size(); ++k)
    r.truth.gap += (z[k] - rho.z_min) / (rho.z_max - rho.z_min) / o.tail;
  r.d = detect_closed(u, c.i, c.R_hat * (1.0 + R_hat_error), tl.f_s, theta, o);
  return r;
}

// Profiles at these gains leave the armature everywhere from the open stop (0.5) through mid-stroke and just
// short of the stop (0.9–0.97) to landed (1, 1.05).
constexpr double kGains[] = {0.5, 0.75, 0.85, 0.9, 0.93, 0.95, 0.97, 1.0, 1.05};

TEST(ClosedDetector, TheGapEstimateFollowsThePlantThroughTheStroke) {
  // Plant of §2, θ̂ = θ, R̂ the plant's own: the only errors left are the trapezoid of λ̂ and the tail average of
  // a moving armature. 20 random devices × 9 profiles.
  int open = 0, mid = 0, closed = 0;
  double worst = 0.0;
  for (std::uint64_t dev = 0; dev < 20; ++dev)
    for (double gain : kGains) {
      const Reading r = read(device_rho(7, dev), SimOptions{}, gain);
      ASSERT_TRUE(r.d.known) << "device " << dev << " gain " << gain;
      worst = std::max(worst, std::abs(r.d.gap - r.truth.gap));
      EXPECT_NEAR(r.d.gap, r.truth.gap, 0.005) << "device " << dev << " gain " << gain;  // 5 µm of the 1 mm stroke
      EXPECT_EQ(r.d.closed, r.truth.gap < ClosedDetectorOptions{}.closed_fraction)
          << "device " << dev << " gain " << gain << " gap " << r.truth.gap;
      (r.truth.gap > 0.9 ? open : r.truth.gap > 0.1 ? mid : closed)++;
    }
  std::printf("open %d, mid-stroke %d, closed %d; worst |gap error| %.2e of the stroke\n", open, mid, closed, worst);
  EXPECT_GT(open, 0);  // every region of the stroke is represented: the test can fail in each
  EXPECT_GT(mid, 10);
  EXPECT_GT(closed, 0);
}

TEST(ClosedDetector, AgreesWithTheTruthUnderTheEffectsADriverLivesWith) {
  // The sensing of the realistic bundle (§11: 1.01 gain, 50 kHz filter, noise + 12-bit ADC; 0.5 mA here) and an
  // eddy loop ε = 0.05; R̂ the plant's own measurement after the hold (same sensor). The gap estimate is worst
  // where the hold runs deep into saturation (device 17: λ ≈ 0.88 θ6, where x1 moves ~4× faster with λ̂ than at
  // 0.8 θ6): there the filter alone errs by 0.094 of the stroke, the whole set by 0.109. A verdict may differ
  // from the truth only within 0.1 of the threshold (100 µm of the 1 mm stroke).
  SimOptions real;
  real.effects.dynamics.eddy_epsilon = 0.05;
  real.effects.current_sensor.gain = 1.01;
  real.effects.current_sensor.cutoff = 50e3;
  real.sensor.current_sigma = 0.5e-3;
  real.sensor.adc = true;
  const double threshold = ClosedDetectorOptions{}.closed_fraction;
  int closed = 0, open = 0;
  double worst = 0.0;
  for (std::uint64_t dev = 0; dev < 20; ++dev)
    for (double gain : kGains) {
      const Reading r = read(device_rho(7, dev), real, gain);
      ASSERT_TRUE(r.d.known) << "device " << dev << " gain " << gain;
      worst = std::max(worst, std::abs(r.d.gap - r.truth.gap));
      EXPECT_NEAR(r.d.gap, r.truth.gap, 0.12) << "device " << dev << " gain " << gain;
      if (std::abs(r.truth.gap - threshold) > 0.1) {
        EXPECT_EQ(r.d.closed, r.truth.gap < threshold) << "device " << dev << " gain " << gain << " gap " << r.truth.gap;
      }
      closed += r.truth.gap < threshold ? 1 : 0;
      open += r.truth.gap > threshold + 0.1 ? 1 : 0;
    }
  std::printf("closed %d, open beyond the band %d; worst |gap error| %.2e of the stroke\n", closed, open, worst);
  EXPECT_GE(closed, 20);  // both verdicts are exercised
  EXPECT_GT(open, 100);
}

// θ_true's flat profile played on the plant of §2 (it lands and is held closed at t_f).
struct Landing {
  Timeline tl;
  Theta theta;
  Profile profile;
  Capture capture;
  double lambda_end = 0.0;  // the plant's flux at the last sample, Wb
};

Landing land(const Rho& rho) {
  Landing l;
  l.theta = theta_of(rho);
  FlatController fc(l.tl, SupplyLimits{});
  EXPECT_TRUE(fc.compute(l.theta, &l.profile).ok());
  SimulatedRelay plant(rho, l.tl, no_pull_in(), SimOptions{});
  EXPECT_TRUE(plant.execute(l.profile.u, 1, &l.capture).ok);
  l.lambda_end = plant.trace().lambda.back();
  return l;
}

TEST(ClosedDetector, AnErrorOfTheResistanceShiftsTheFluxByItsIntegral) {
  // λ̂ is linear in R̂: λ̂(R̂ (1 + δ)) − λ̂(R̂) = −δ R̂ ∫ i dt (the same trapezoid). This is why the detector
  // needs the R̂ of the operation itself: over the 8 ms window ∫ i dt ≈ 1e-3 A·s, so δ = 1 % moves λ̂ by
  // ~6e-4 Wb of ~0.019, the gap estimate by ~0.15 of the stroke (docs/strategies.md).
  const Rho rho = device_rho(7, 4);
  const Landing l = land(rho);
  const std::vector<double>& i = l.capture.i;
  ClosedDetectorOptions one;
  one.tail = 1;
  const ClosedDetection a = detect_closed(l.profile.u, i, rho.R, l.tl.f_s, l.theta, one);
  const ClosedDetection b = detect_closed(l.profile.u, i, rho.R * 1.01, l.tl.f_s, l.theta, one);
  double integral = 0.0;
  for (std::size_t k = 0; k + 1 < i.size(); ++k) integral += 0.5 * (i[k] + i[k + 1]) / l.tl.f_s;
  EXPECT_NEAR(b.lambda_end - a.lambda_end, -0.01 * rho.R * integral, 1e-12);
  EXPECT_TRUE(a.closed);
}

TEST(ClosedDetector, FluxEstimateIsTheCoilEquationsIntegral) {
  // On the plant of §2 with θ̂ = θ and R̂ = R, λ̂ at t_f is the plant's flux, and it is the flux the held
  // reluctance it gives with the measured current is the closed stop's, θ9, to the model's accuracy.
  const Rho rho = device_rho(7, 3);
  const Landing l = land(rho);
  const ClosedDetection d = detect_closed(l.profile.u, l.capture.i, rho.R, l.tl.f_s, l.theta);
  ASSERT_TRUE(d.known);
  EXPECT_TRUE(d.closed);
  EXPECT_NEAR(d.lambda_end, l.lambda_end, 2e-3 * l.lambda_end);
  EXPECT_NEAR(d.gap, 0.0, 0.005);  // 5 µm of the stroke
}

TEST(ClosedDetector, CannotTellWithoutAUsableFluxOrResistance) {
  const Theta theta = theta_of(Rho::nominal());
  const std::vector<double> zero(800, 0.0);
  EXPECT_FALSE(detect_closed(zero, zero, 50.0, 1e5, theta).known);  // no flux
  std::vector<double> u(800, 5.01), i(800, 0.1);  // λ̂ 8e-5 Wb at t_f: readable
  EXPECT_FALSE(detect_closed(u, i, std::nan(""), 1e5, theta).known);
  EXPECT_FALSE(detect_closed(u, i, 0.0, 1e5, theta).known);
  EXPECT_TRUE(detect_closed(u, i, 50.0, 1e5, theta).known);
  const std::vector<double> saturating(800, 100.0);
  EXPECT_FALSE(detect_closed(saturating, i, 50.0, 1e5, theta).known);  // λ̂ ≥ θ6: beyond the model of §3
  i[790] = std::nan("");
  EXPECT_FALSE(detect_closed(u, i, 50.0, 1e5, theta).known);  // NaN never becomes a verdict
}

}  // namespace
}  // namespace r2r
