// The generic held description against the parametric form (identify/held_description.hpp) on single captures
// of the simulated relay: F ~ 1 where the plant is the model's (held open and held closed, quiet and noisy
// sensor), F ≫ 1 through a sensor of a form the model lacks (tests/support/out_of_class_plants.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "r2r/control/flat_controller.hpp"
#include "r2r/identify/held_description.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"
#include "support/out_of_class_plants.hpp"

namespace r2r {
namespace {

struct Played {
  std::vector<double> u;
  Capture capture;
};

Played play(const Rho& rho, const SimOptions& options, std::int64_t operation) {
  const Timeline tl;
  FlatController fc(tl, SupplyLimits{});
  Profile profile;
  EXPECT_TRUE(fc.compute(theta_of(rho), &profile).ok());
  Played p;
  p.u = profile.u;
  PullIn no_pull_in;
  no_pull_in.max_duration = 0.0;
  SimulatedRelay plant(rho, tl, no_pull_in, options);
  EXPECT_TRUE(plant.execute(p.u, operation, &p.capture).ok);
  return p;
}

SimOptions noisy_sensor() {
  SimOptions o;
  o.sensor.current_sigma = 1e-3;
  o.sensor.adc = true;
  return o;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The hold of θ's own landing profile: the armature is closed from shortly after t_ref (no bounce: the flat
// profile lands at zero speed on the device it was computed for).
int hold_from(const Timeline& tl) { return static_cast<int>(std::lround((tl.t_ref() + 0.3e-3) * tl.f_s)); }

struct Fs {
  std::vector<double> open, both;
};

Fs compare_over(const Rho& rho, const SimOptions& options, int operations, const testing::OutOfClass& fx = {}) {
  const Timeline tl;
  const Theta th = theta_of(rho);
  Fs out;
  for (int op = 1; op <= operations; ++op) {
    Played p = play(rho, options, op);
    p.capture.i = testing::resonant(p.capture.i, fx.sensor_f0, fx.sensor_zeta, tl.f_s);
    const HeldComparison a =
        compare_held(p.u, p.capture.i, p.capture.R_hat, tl.f_s, open_balance_flux(th), th(6), 0.0, 2e-5);
    const HeldComparison b = compare_held(p.u, p.capture.i, p.capture.R_hat, tl.f_s, open_balance_flux(th), th(6),
                                          0.0, 2e-5, hold_from(tl));
    EXPECT_TRUE(a.known && b.known) << "operation " << op;
    EXPECT_GT(b.samples_closed, 50);
    out.open.push_back(a.F);
    out.both.push_back(b.F);
    if (op == 1)
      std::printf("  open n %d rms_p %.3g rms_g %.3g sigma %.3g; closed n %d rms_p %.3g rms_g %.3g\n", a.samples,
                  a.rms_parametric, a.rms_generic, a.sigma, b.samples_closed, b.rms_parametric, b.rms_generic);
  }
  std::printf("  F median open %.3g, open + closed %.3g\n", median(out.open), median(out.both));
  return out;
}

TEST(HeldDescription, InClassTheGenericDescriptionExplainsNoMore) {
  // θ's own profile on 3 devices: F far below 1 on a quiet sensor (the parametric form is exact to 1e-7 A), and a
  // median of ~1 over 20 noise draws of 1 mA + ADC (the nested F test's expectation), held open and held closed.
  for (std::uint64_t dev : {0u, 1u, 2u}) {
    const Rho rho = device_rho(5, dev);
    const Fs quiet = compare_over(rho, {}, 1);
    EXPECT_LT(quiet.open[0], 0.01) << "device " << dev;
    EXPECT_LT(quiet.both[0], 0.01) << "device " << dev;
    const Fs noisy = compare_over(rho, noisy_sensor(), 20);
    EXPECT_LT(median(noisy.open), 1.6) << "device " << dev;
    EXPECT_LT(median(noisy.both), 1.6) << "device " << dev;
  }
}

TEST(HeldDescription, WhiteNoiseOnTheExactCurrentIsNotExplained) {
  // The measured current enters λ; without the refits of λ with the parametric current the generic description
  // picked up the noise itself (F median 5 at order 2). With them F ~ 1 at every order.
  const Timeline tl;
  const Rho rho = device_rho(5, 0);
  const Theta th = theta_of(rho);
  const Played p = play(rho, {}, 1);
  std::mt19937 g(3);
  std::normal_distribution<double> nd(0.0, 1e-3);
  for (int order : {1, 2, 3}) {
    HeldDescriptionOptions o;
    o.order = order;
    std::vector<double> F;
    for (int r = 0; r < 20; ++r) {
      std::vector<double> i = p.capture.i;
      for (double& x : i) x += nd(g);
      F.push_back(compare_held(p.u, i, p.capture.R_hat, tl.f_s, open_balance_flux(th), th(6), 0.0, 2e-5, -1, o).F);
    }
    EXPECT_LT(median(F), 1.6) << "order " << order;
    EXPECT_GT(median(F), 0.4) << "order " << order;
  }
}

TEST(HeldDescription, ARingingSensorIsExplainedByTheGenericOneOnly) {
  // A sensor ringing at 20 kHz (ζ 0.3) on a quiet sensor: the hold's flux ramp leaves 1–5 µA the parametric form
  // cannot fit and the generic one removes 60–75 % of, where in class the parametric one leaves < 0.5 µA. Below
  // held_noise (20 µA), so F stays below 1 on this profile (a landing profile's own, at zero speed); the run test
  // shows a strategy's profiles exciting more.
  const testing::OutOfClass ringing{0, 0, 20e3, 0.3, 0};
  const Timeline tl;
  for (std::uint64_t dev : {0u, 1u, 2u}) {
    const Rho rho = device_rho(5, dev);
    const Theta th = theta_of(rho);
    const double x3 = open_balance_flux(th);
    Played p = play(rho, {}, 1);
    const HeldComparison in = compare_held(p.u, p.capture.i, p.capture.R_hat, tl.f_s, x3, th(6), 0.0, 2e-5,
                                           hold_from(tl));
    p.capture.i = testing::resonant(p.capture.i, ringing.sensor_f0, ringing.sensor_zeta, tl.f_s);
    const HeldComparison out = compare_held(p.u, p.capture.i, p.capture.R_hat, tl.f_s, x3, th(6), 0.0, 2e-5,
                                            hold_from(tl));
    ASSERT_TRUE(in.known && out.known);
    EXPECT_LT(in.rms_parametric, 5e-7) << "device " << dev;
    EXPECT_GT(out.rms_parametric, 1e-6) << "device " << dev;
    EXPECT_LT(out.rms_generic, 0.5 * out.rms_parametric) << "device " << dev;
  }
}

TEST(HeldDescription, BadInputIsNotKnown) {
  const Timeline tl;
  const Rho rho = device_rho(5, 0);
  const Theta th = theta_of(rho);
  Played p = play(rho, {}, 1);
  const double x3 = open_balance_flux(th);
  EXPECT_FALSE(compare_held(p.u, p.capture.i, std::nan(""), tl.f_s, x3, th(6), 0.0, 2e-5).known);
  EXPECT_FALSE(compare_held(p.u, p.capture.i, p.capture.R_hat, tl.f_s, x3, -1.0, 0.0, 2e-5).known);
  EXPECT_FALSE(compare_held(p.u, p.capture.i, p.capture.R_hat, tl.f_s, std::nan(""), th(6), 0.0, 2e-5).known);
  HeldDescriptionOptions o;
  o.order = 4;
  EXPECT_FALSE(compare_held(p.u, p.capture.i, p.capture.R_hat, tl.f_s, x3, th(6), 0.0, 2e-5, -1, o).known);
  p.capture.i[60] = std::nan("");
  const HeldComparison c = compare_held(p.u, p.capture.i, p.capture.R_hat, tl.f_s, x3, th(6), 0.0, 2e-5);
  EXPECT_FALSE(c.known);
  EXPECT_TRUE(std::isnan(c.F));
}

}  // namespace
}  // namespace r2r
