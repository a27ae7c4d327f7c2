// The `closed` detector of a driver without a position sensor (control/closed_detector.hpp), checked against
// the simulated relay's truth: over random devices, profiles that land, land late, or never close, and the plant
// effects a driver lives with (eddy currents, sensor gain and offset, noise + ADC, a wrong R̂).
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

struct Tally {
  int closed = 0, open = 0, false_closed = 0, missed_closed = 0, unknown = 0;
};

// Plays θ_true's flat profile scaled by `gain` (1: lands on time; < 1: late or never) on device `d` and
// compares the detector with the plant's truth at t_f.
void check(const Rho& rho, const SimOptions& options, double gain, double R_hat_error, Tally* t) {
  const Timeline tl;
  const Theta theta = theta_of(rho);
  FlatController fc(tl, SupplyLimits{});
  Profile profile;
  ASSERT_TRUE(fc.compute(theta, &profile).ok());
  std::vector<double> u = profile.u;
  for (double& x : u) x *= gain;
  SimulatedRelay plant(rho, tl, no_pull_in(), options);
  Capture c;
  ASSERT_TRUE(plant.execute(u, 1, &c).ok);
  const bool truth = plant.trace().closed_in_window;
  // R̂ as a driver has it: measured after the hold with the same sensor (c.R_hat), then off by R_hat_error.
  const ClosedDetection d = detect_closed(u, c.i, c.R_hat * (1.0 + R_hat_error), tl.f_s, theta);
  if (!d.known) {
    ++t->unknown;
    return;
  }
  (truth ? t->closed : t->open)++;
  if (d.closed && !truth) ++t->false_closed;
  if (!d.closed && truth) ++t->missed_closed;
}

TEST(ClosedDetector, AgreesWithTheTruthOverRandomDevicesProfilesAndEffects) {
  // Effects of §11 a driver cannot remove: eddy loop ε = 0.05, sensor gain 1.01 and 2 mA offset, 0.5 mA noise
  // + 12-bit ADC; R̂ the plant's own measurement after the hold (same sensor). Profiles: θ_true's flat profile
  // (lands and is held closed at t_f) and the same at 75 % and 50 % (the armature never leaves the open stop).
  SimOptions plain;
  SimOptions real = plain;
  real.effects.dynamics.eddy_epsilon = 0.05;
  real.effects.current_sensor.gain = 1.01;
  real.effects.current_sensor.offset = 2e-3;
  real.sensor.current_sigma = 0.5e-3;
  real.sensor.adc = true;
  Tally t;
  for (std::uint64_t d = 0; d < 20; ++d) {
    const Rho rho = device_rho(7, d);
    for (double gain : {1.0, 0.75, 0.5})
      for (const SimOptions* o : {&plain, &real}) check(rho, *o, gain, 0.0, &t);
  }
  std::printf("closed %d, open %d, false closed %d, missed closed %d, unknown %d\n", t.closed, t.open,
              t.false_closed, t.missed_closed, t.unknown);
  EXPECT_EQ(t.closed, 40);  // both classes are represented: the test can fail both ways
  EXPECT_EQ(t.open, 80);
  EXPECT_EQ(t.false_closed, 0);
  EXPECT_EQ(t.missed_closed, 0);
  EXPECT_EQ(t.unknown, 0);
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
  // ~6e-4 Wb of ~0.019 (at +1 % some closures of the test above are missed; docs/strategies.md).
  const Rho rho = device_rho(7, 4);
  const Landing l = land(rho);
  const std::vector<double>& i = l.capture.i;
  const int tail = 1;
  const ClosedDetection a = detect_closed(l.profile.u, i, rho.R, l.tl.f_s, l.theta, tail);
  const ClosedDetection b = detect_closed(l.profile.u, i, rho.R * 1.01, l.tl.f_s, l.theta, tail);
  double integral = 0.0;
  for (std::size_t k = 0; k + 1 < i.size(); ++k) integral += 0.5 * (i[k] + i[k + 1]) / l.tl.f_s;
  EXPECT_NEAR(b.lambda_end - a.lambda_end, -0.01 * rho.R * integral, 1e-12);
  EXPECT_TRUE(a.closed);
}

TEST(ClosedDetector, FluxEstimateIsTheCoilEquationsIntegral) {
  // On the plant of §2 with θ̂ = θ and R̂ = R, λ̂ at t_f is the plant's flux, and it is the flux the held
  // current of §3 gives a closed armature at the measured current (position 1) to the model's accuracy.
  const Rho rho = device_rho(7, 3);
  const Landing l = land(rho);
  const ClosedDetection d = detect_closed(l.profile.u, l.capture.i, rho.R, l.tl.f_s, l.theta);
  ASSERT_TRUE(d.known);
  EXPECT_TRUE(d.closed);
  EXPECT_NEAR(d.lambda_end, l.lambda_end, 2e-3 * l.lambda_end);
  EXPECT_NEAR(d.position, 1.0, 0.05);
}

TEST(ClosedDetector, CannotTellWithoutAUsableFluxOrResistance) {
  const Theta theta = theta_of(Rho::nominal());
  const std::vector<double> zero(800, 0.0);
  EXPECT_FALSE(detect_closed(zero, zero, 50.0, 1e5, theta).known);  // no flux
  std::vector<double> u(800, 10.0), i(800, 0.1);
  EXPECT_FALSE(detect_closed(u, i, std::nan(""), 1e5, theta).known);
  EXPECT_FALSE(detect_closed(u, i, 0.0, 1e5, theta).known);
  i[790] = std::nan("");
  EXPECT_FALSE(detect_closed(u, i, 50.0, 1e5, theta).known);  // NaN never becomes a verdict
}

}  // namespace
}  // namespace r2r
