// The reading model (identify/reading_model.hpp): the open stop's reluctance θ8 identified from the held-open
// samples of whatever profile was played, and the armature reading made through it against the simulated relay's
// truth, over random devices and profiles that leave the armature anywhere in its stroke.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "r2r/control/closed_detector.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/identify/reading_model.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

PullIn no_pull_in() {
  PullIn p;
  p.max_duration = 0.0;  // the window only: the truth is the state at t_f
  return p;
}

struct Played {
  std::vector<double> u;
  Capture capture;
  double truth_gap = 0.0;  // over the detector's tail samples, a fraction of the stroke
};

// θ_true's flat profile scaled by `gain` (< 1: late, half-way or never; ≥ 1: lands) on `rho`, as operation
// `operation` (the noise streams are keyed by it).
Played play(const Rho& rho, double gain, const SimOptions& options = {}, std::int64_t operation = 1) {
  const Timeline tl;
  FlatController fc(tl, SupplyLimits{});
  Profile profile;
  EXPECT_TRUE(fc.compute(theta_of(rho), &profile).ok());
  Played p;
  p.u = profile.u;
  for (double& x : p.u) x *= gain;
  SimulatedRelay plant(rho, tl, no_pull_in(), options);
  EXPECT_TRUE(plant.execute(p.u, operation, &p.capture).ok);
  const std::vector<double>& z = plant.trace().z;
  const int tail = ClosedDetectorOptions{}.tail;
  for (std::size_t k = z.size() - static_cast<std::size_t>(tail); k < z.size(); ++k)
    p.truth_gap += (z[k] - rho.z_min) / (rho.z_max - rho.z_min) / tail;
  return p;
}

constexpr double kGains[] = {0.5, 0.75, 0.85, 0.9, 0.95, 1.0, 1.05};

TEST(ReadingModel, IdentifiesTheOpenStopWhereverTheArmatureEndedUp) {
  // 20 random devices of ±5 %: θ8 = R_g0 + k_g z_max, θ5 and θ6 within 1 % of the device's own after one
  // operation, for profiles that leave the armature at the open stop, mid-stroke or closed (the identification
  // uses only the samples before the armature can move).
  const Theta nominal = theta_of(Rho::nominal());
  double worst = 0.0;
  for (std::uint64_t dev = 0; dev < 20; ++dev) {
    const Rho rho = device_rho(7, dev);
    for (double gain : kGains) {
      ReadingModel m(nominal);
      EXPECT_FALSE(m.known());
      const Played p = play(rho, gain);
      ASSERT_TRUE(m.identify(p.u, p.capture.i, p.capture.R_hat, Timeline{}.f_s)) << dev << " " << gain;
      ASSERT_TRUE(m.known());
      const double error = m.theta()(8) / theta_of(rho)(8) - 1.0;
      worst = std::max(worst, std::abs(error));
      EXPECT_NEAR(error, 0.0, 0.01) << "device " << dev << " gain " << gain;
      EXPECT_NEAR(m.theta()(5) / theta_of(rho)(5), 1.0, 0.01) << "device " << dev << " gain " << gain;
      EXPECT_NEAR(m.theta()(6) / theta_of(rho)(6), 1.0, 0.01) << "device " << dev << " gain " << gain;
      EXPECT_EQ(m.theta()(9), nominal(9));  // the closed stop stays nominal
    }
  }
  RecordProperty("worst_theta8_error", std::to_string(worst));
}

TEST(ReadingModel, ReadsTheArmatureOfRandomDevicesThroughTheIdentifiedModel) {
  // The closed/not-closed verdict through the reading model against the simulator's gap: the gap within 0.03 of
  // the stroke (the nominal θ9 of a ±5 % device moves it by up to ~2.5 %), and the verdict right wherever the
  // truth is not within that of the threshold.
  const Theta nominal = theta_of(Rho::nominal());
  const double threshold = ClosedDetectorOptions{}.closed_fraction;
  int open = 0, closed = 0;
  double worst = 0.0;
  for (std::uint64_t dev = 0; dev < 20; ++dev) {
    const Rho rho = device_rho(11, dev);
    for (double gain : kGains) {
      const Played p = play(rho, gain);
      ReadingModel m(nominal);
      ASSERT_TRUE(m.identify(p.u, p.capture.i, p.capture.R_hat, Timeline{}.f_s));
      const ClosedDetection d = detect_closed(p.u, p.capture.i, p.capture.R_hat, Timeline{}.f_s, m.theta());
      ASSERT_TRUE(d.known);
      worst = std::max(worst, std::abs(d.gap - p.truth_gap));
      EXPECT_NEAR(d.gap, p.truth_gap, 0.03) << "device " << dev << " gain " << gain;
      if (std::abs(p.truth_gap - threshold) < 0.03) continue;
      EXPECT_EQ(d.closed, p.truth_gap < threshold) << "device " << dev << " gain " << gain << " gap " << p.truth_gap;
      (p.truth_gap < threshold ? closed : open)++;
    }
  }
  EXPECT_GT(open, 20);  // both verdicts are tested
  EXPECT_GT(closed, 10);
  RecordProperty("worst_gap_error", std::to_string(worst));
  std::printf("worst |gap error| %.3g of the stroke\n", worst);
}

TEST(ReadingModel, UnderSensorNoiseItReadsWhatItsUncertaintyAllowsAndNeverAWrongVerdict) {
  // 1 mA of white current noise and a 12-bit ADC over ±1 A (the realistic bundle's sensor, §11.4): one pre-flux
  // does not decide θ5 and θ6 (errors of several % after 9 operations), and a closed armature, read at the hold's
  // flux near saturation, moves by ~0.1 of the stroke per % of θ6. The reading is known only where every θ within
  // the estimates' spread gives the same verdict. Over 12 random devices and the gains of the other tests: the
  // noise estimated from one operation's held-open samples (a few dozen) is the sensor's (σ² + Δ²/12, within 50 %); no known verdict is
  // wrong (away from the threshold by 0.03 of the stroke); an armature at the open stop is always known (the
  // safety alarm's case: a relay that does not pull in).
  const Theta nominal = theta_of(Rho::nominal());
  SimOptions noisy;
  noisy.sensor.current_sigma = 1e-3;
  noisy.sensor.adc = true;
  const double step = 2.0 * noisy.sensor.adc_range / std::pow(2.0, noisy.sensor.adc_bits);
  const double sigma = std::sqrt(1e-6 + step * step / 12.0);
  const double threshold = ClosedDetectorOptions{}.closed_fraction;
  int known_open = 0, at_open_stop = 0, known_closed = 0, closed = 0;
  for (std::uint64_t dev = 0; dev < 12; ++dev) {
    const Rho rho = device_rho(13, dev);
    noisy.device_index = dev;
    ReadingModel m(nominal);
    for (std::int64_t k = 1; k <= 9; ++k) {
      const Played p = play(rho, 1.0, noisy, k);
      m.identify(p.u, p.capture.i, p.capture.R_hat, Timeline{}.f_s);
    }
    ASSERT_TRUE(m.known()) << "device " << dev;
    EXPECT_TRUE(m.trusted()) << "device " << dev << ": residual " << m.residual_rms() << " A, noise " << m.noise();
    EXPECT_NEAR(m.noise() / sigma, 1.0, 0.5) << "device " << dev;
    for (double gain : kGains) {
      const Played p = play(rho, gain, noisy, 20);
      const ClosedDetection d = m.read(p.u, p.capture.i, p.capture.R_hat, Timeline{}.f_s);
      const bool truth = p.truth_gap < threshold;
      if (p.truth_gap > 0.95) ++at_open_stop, known_open += d.known ? 1 : 0;
      if (truth) ++closed, known_closed += d.known ? 1 : 0;
      if (d.known && std::abs(p.truth_gap - threshold) > 0.03) {
        EXPECT_EQ(d.closed, truth) << "device " << dev << " gain " << gain << " gap " << p.truth_gap << " read "
                                   << d.gap;
      }
    }
  }
  EXPECT_EQ(known_open, at_open_stop);
  EXPECT_GT(at_open_stop, 20);
  RecordProperty("closed_armatures_known", std::to_string(known_closed) + " of " + std::to_string(closed));
  std::printf("1 mA + 12-bit ADC: %d of %d armatures at the open stop read, %d of %d closed ones\n", known_open,
              at_open_stop, known_closed, closed);
}

TEST(ReadingModel, NothingIsIdentifiedFromNoFluxOrFromNaN) {
  const Theta nominal = theta_of(Rho::nominal());
  ReadingModel m(nominal);
  const std::vector<double> zero(800, 0.0);
  EXPECT_FALSE(m.identify(zero, zero, 50.0, 1e5));
  Played p = play(Rho::nominal(), 1.0);
  p.capture.i[40] = std::nan("");
  EXPECT_FALSE(m.identify(p.u, p.capture.i, p.capture.R_hat, 1e5));
  EXPECT_FALSE(m.identify(p.u, p.capture.i, std::nan(""), 1e5));
  EXPECT_FALSE(m.known());
  EXPECT_EQ(m.theta()(8), nominal(8));
}

TEST(ReadingModel, ItsReadingDoesNotDependOnAStrategysTheta) {
  // The same capture read through the reading model and through a θ̂ that is no model of the current (θ5
  // doubled, θ6 and θ9 halved, θ8 + 50 %: what a strategy adapting on v_c may hold): the identified model reads
  // the landed armature closed, the strategy's θ̂ does not.
  const Rho rho = device_rho(1, 3);
  const Played p = play(rho, 1.0);
  ASSERT_LT(p.truth_gap, 0.01);
  const Theta nominal = theta_of(Rho::nominal());
  ReadingModel m(nominal);
  ASSERT_TRUE(m.identify(p.u, p.capture.i, p.capture.R_hat, 1e5));
  const ClosedDetection read = detect_closed(p.u, p.capture.i, p.capture.R_hat, 1e5, m.theta());
  ASSERT_TRUE(read.known);
  EXPECT_TRUE(read.closed);
  Theta absurd = nominal;
  absurd(5) *= 2.0, absurd(6) *= 0.5, absurd(8) *= 1.5, absurd(9) *= 0.5;
  const ClosedDetection through_absurd = detect_closed(p.u, p.capture.i, p.capture.R_hat, 1e5, absurd);
  EXPECT_TRUE(!through_absurd.known || !through_absurd.closed);
}

}  // namespace
}  // namespace r2r


namespace r2r {
namespace {

// A coil held open whose iron saturates by a law of another form than §3's: i = λ (θ8 + θ5 h(λ/θ6)). With
// h(x) = 1/(1 − x) it is the model's own law; with h(x) = 1/sqrt(1 − x²) (a test plant that neither the model
// nor the simulator offers) the fit cannot explain the current. RK4 at 0.1 µs, the current sampled at 100 kHz,
// a constant 8 V from rest.
struct HeldOpenCoil {
  std::vector<double> u, i;
};
HeldOpenCoil held_open_coil(double (*h)(double)) {
  const Theta th = theta_of(Rho::nominal());
  const double R = th(7);
  auto current = [&](double lambda) { return lambda * (th(8) + th(5) * h(lambda / th(6))); };
  HeldOpenCoil c;
  const int samples = 800, sub = 100;
  const double dt = 1e-5 / sub;
  double lambda = 0.0;
  for (int k = 0; k < samples; ++k) {
    c.u.push_back(8.0);
    c.i.push_back(current(lambda));
    for (int s = 0; s < sub; ++s) {
      auto f = [&](double l) { return 8.0 - R * current(l); };
      const double k1 = f(lambda), k2 = f(lambda + 0.5 * dt * k1), k3 = f(lambda + 0.5 * dt * k2),
                   k4 = f(lambda + dt * k3);
      lambda += dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
  }
  return c;
}

TEST(ReadingModel, OnAnIronOfAnotherSaturationLawTheHeldOpenFitCannotTellAndTheClosedReadingShiftsBy) {
  // What the held-open segment can and cannot see. On the model's own law the fit is exact (θ8 within 0.1 %).
  // On an iron saturating as 1/sqrt(1 − x²) it fits just as well (the two laws differ little below half of
  // saturation), so its residual cannot flag it; the reading of a closed armature at the hold flux (0.84 θ6)
  // extrapolates the fitted law and shifts by the amount printed, which must stay below the closed threshold of
  // 0.1 of the stroke for the verdict to hold. docs/strategies.md, "The armature reading".
  const Theta nominal = theta_of(Rho::nominal());
  const double R = nominal(7);
  ReadingModel own(nominal), other(nominal);
  const HeldOpenCoil a = held_open_coil([](double x) { return 1.0 / (1.0 - x); });
  const HeldOpenCoil b = held_open_coil([](double x) { return 1.0 / std::sqrt(1.0 - x * x); });
  ASSERT_TRUE(own.identify(a.u, a.i, R, 1e5));
  EXPECT_TRUE(own.trusted()) << "residual " << own.residual_rms() << " A";
  EXPECT_NEAR(own.theta()(8) / nominal(8), 1.0, 1e-3);
  ASSERT_TRUE(other.identify(b.u, b.i, R, 1e5));
  // The closed armature of that iron at the hold flux, read through the fitted model.
  const double lambda = 0.84 * nominal(6);
  const double i = lambda * (nominal(9) + nominal(5) / std::sqrt(1.0 - 0.84 * 0.84));
  const Theta& m = other.theta();
  const double x1 = i / lambda - m(5) / (1.0 - lambda / m(6));
  const double gap = (x1 - m(9)) / (m(8) - m(9));
  std::printf("another saturation law: held-open residual %.2e A, a closed armature read at gap %.3f of the stroke\n",
              other.residual_rms(), gap);
  RecordProperty("closed_gap_read_other_law", std::to_string(gap));
  EXPECT_LT(std::abs(gap), ClosedDetectorOptions{}.closed_fraction);
}

}  // namespace
}  // namespace r2r
