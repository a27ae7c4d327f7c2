// The total lag between voltage and sensed current from the held-open pre-flux (identify/sensor_lag.hpp), against
// the simulated relay's own sensor delay, anti-alias filter and driver lag over random devices, and the case where
// it must say "not identifiable": an iron that may have an eddy loop, whose θ10 λ̇ the lag mimics.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "r2r/control/flat_controller.hpp"
#include "r2r/identify/reading_model.hpp"
#include "r2r/identify/sensor_lag.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

struct Plant {
  const char* name;
  int delay;          // samples
  double cutoff;      // Hz (0: none)
  double driver_lag;  // s
  double lag() const {
    return delay / Timeline{}.f_s + (cutoff > 0.0 ? 1.0 / (2.0 * M_PI * cutoff) : 0.0) + driver_lag;
  }
};

// θ_true's flat profile on `rho` as operation 1, identified as r2r does: the reading model, then the lag from it.
SensorLag lag_of(const Rho& rho, const Plant& p, bool eddy_in_model, const SimOptions& base = {}) {
  const Timeline tl;
  FlatController fc(tl, SupplyLimits{});
  Profile profile;
  EXPECT_TRUE(fc.compute(theta_of(rho), &profile).ok());
  SimOptions o = base;
  o.effects.current_sensor.delay = p.delay;
  o.effects.current_sensor.cutoff = p.cutoff;
  o.effects.driver.lag = p.driver_lag;
  PullIn pull_in;
  pull_in.max_duration = 0.0;
  SimulatedRelay plant(rho, tl, pull_in, o);
  Capture c;
  EXPECT_TRUE(plant.execute(profile.u, 1, &c).ok);
  const Theta nominal = theta_of(Rho::nominal());
  ReadingModel m(nominal);
  EXPECT_TRUE(m.identify(profile.u, c.i, c.R_hat, tl.f_s));
  return identify_sensor_lag(profile.u, c.i, c.R_hat, tl.f_s, nominal, m.theta(), eddy_in_model);
}

const Plant kPlants[] = {{"none", 0, 0.0, 0.0},          {"delay 1", 1, 0.0, 0.0},
                         {"filter 50 kHz", 0, 5e4, 0.0}, {"filter 20 kHz", 0, 2e4, 0.0},
                         {"driver lag 5 us", 0, 0.0, 5e-6}, {"delay 1 + 50 kHz", 1, 5e4, 0.0}};

TEST(SensorLag, OnAnIronWithoutEddyLoopItIsTheSumOfDelayFilterAndDriverLag) {
  // 20 random devices of ±5 % × each lag of the robustness sweep and a sum of two: δ = d/f_s + 1/(2π f_c) + τ_u
  // identified from one operation within 6 % + 0.1 µs (measured, worst of 20: 0.28 µs of 10, 0.10 of 3.2, 0.43 of
  // 8.0, 0.18 of 5, 0.59 of 13.2, all short: the first-order shift misses the filter's and the profile's
  // curvature), and no lag read where there is none (1e-9 s).
  for (const Plant& p : kPlants) {
    double worst = 0.0;
    for (std::uint64_t dev = 0; dev < 20; ++dev) {
      const SensorLag l = lag_of(device_rho(5, dev), p, false);
      ASSERT_TRUE(l.identifiable) << p.name << " device " << dev << ": " << l.why_not;
      EXPECT_NEAR(l.lag, p.lag(), 0.06 * p.lag() + 0.1e-6) << p.name << " device " << dev;
      EXPECT_LT(l.uncertainty, 0.2e-6) << p.name;
      worst = std::max(worst, std::abs(l.lag - p.lag()));
    }
    std::printf("%-18s lag %5.2f us: worst error %.3f us\n", p.name, p.lag() * 1e6, worst * 1e6);
  }
}

TEST(SensorLag, WithTheEddyLoopFreeItSaysNotIdentifiableRatherThanAValue) {
  // θ10 λ̇ and the lag's −δ g'(λ) u differ only through the variation of g' over the segment: fitted together,
  // δ's 1σ is 30–50 µs on a quiet sensor (a 1-sample delay is 10 µs), so the lag is never given a value.
  for (const Plant& p : kPlants) {
    for (std::uint64_t dev = 0; dev < 5; ++dev) {
      const SensorLag l = lag_of(device_rho(5, dev), p, true);
      EXPECT_FALSE(l.identifiable) << p.name << " device " << dev << ": " << l.lag;
      EXPECT_TRUE(std::isnan(l.lag));
      EXPECT_GT(l.uncertainty, 10e-6) << p.name;
    }
  }
}

TEST(SensorLag, AnEddyLoopTakenForNoneIsNotReadAsALag) {
  // ε = 0.01, 0.03, 0.1 with a 50 kHz filter, the model assuming θ10 = 0: the eddy share reads as a lag of tens of
  // µs below zero, which no sensor has: not identifiable (never the −44 µs the fit gives at ε = 0.03).
  for (double epsilon : {0.01, 0.03, 0.1}) {
    SimOptions o;
    o.effects.dynamics.eddy_epsilon = epsilon;
    for (std::uint64_t dev = 0; dev < 5; ++dev) {
      const SensorLag l = lag_of(device_rho(5, dev), kPlants[2], false, o);
      EXPECT_FALSE(l.identifiable) << "epsilon " << epsilon << " device " << dev << ": " << l.lag;
    }
  }
}

TEST(SensorLag, UnderTheRealisticSensorNoiseOneOperationDoesNotDecide) {
  // 1 mA of white noise (the realistic bundle's): the 1σ of one operation's lag is ~10 µs with θ10 = 0 (~200 µs
  // with θ10 free), above the bound: not identifiable, whatever the lag.
  SimOptions noisy;
  noisy.sensor.current_sigma = 1e-3;
  for (std::uint64_t dev = 0; dev < 5; ++dev) {
    const SensorLag l = lag_of(device_rho(5, dev), kPlants[1], false, noisy);
    EXPECT_FALSE(l.identifiable) << dev << ": " << l.lag;
    EXPECT_GT(l.uncertainty, 3e-6);
    EXPECT_LT(l.uncertainty, 30e-6);
  }
}

TEST(SensorLag, TheReadingModelsTheta10IsTheEddyLoopsAndALagReadsAsANegativeOne) {
  // The reading model's θ10 (reading_model.hpp): ε/R on an eddy plant; on a plant without one, a lag δ reads as
  // θ10 ≈ −δ ḡ' (ḡ' ≈ 13 H⁻¹, the held-open current's slope): −0.12 mS for one sample at 100 kHz.
  const Timeline tl;
  const Theta nominal = theta_of(Rho::nominal());
  for (std::uint64_t dev = 0; dev < 5; ++dev) {
    const Rho rho = device_rho(5, dev);
    FlatController fc(tl, SupplyLimits{});
    Profile profile;
    ASSERT_TRUE(fc.compute(theta_of(rho), &profile).ok());
    PullIn pull_in;
    pull_in.max_duration = 0.0;
    for (int delay : {0, 1}) {
      SimOptions o;
      o.effects.dynamics.eddy_epsilon = delay == 0 ? 0.03 : 0.0;
      o.effects.current_sensor.delay = delay;
      SimulatedRelay plant(rho, tl, pull_in, o);
      Capture c;
      ASSERT_TRUE(plant.execute(profile.u, 1, &c).ok);
      ReadingModel m(nominal);
      ASSERT_TRUE(m.identify(profile.u, c.i, c.R_hat, tl.f_s));
      if (delay == 0)
        EXPECT_NEAR(m.theta10() / (0.03 / rho.R), 1.0, 0.02) << dev;
      else
        EXPECT_NEAR(m.theta10(), -10e-6 * 13.0, 0.2 * 10e-6 * 13.0) << dev;
    }
  }
}

TEST(SensorLag, AnUndescribedDriverDropThatTheFitShowsIsNotReadAsALag) {
  // 0.5 V of drop the model does not know biases λ̂ by V_d t; the held-open fit then leaves ~7 µA rms and would
  // read a lag of +26 µs: not identifiable. (0.1 V leaves 1.7 µA and reads as +6.5 µs: a drop must be described
  // for the lag to mean anything; docs/results/identification.md.)
  SimOptions o;
  o.effects.driver.drop = 0.5;
  for (std::uint64_t dev = 0; dev < 5; ++dev) {
    const SensorLag l = lag_of(device_rho(5, dev), kPlants[1], false, o);
    EXPECT_FALSE(l.identifiable) << dev << ": " << l.lag;
    EXPECT_GT(l.residual, SensorLagOptions{}.max_residual);
  }
}

}  // namespace
}  // namespace r2r
