// What a capture shows of R (experiment/capture_resistance.hpp): a settled and a settling hold give u_hold / i_∞
// (the settling one by extrapolation, exact for a first-order decay); a decay that is not first order, a voltage
// that changes (a flux loop's), a short hold or a noisy one give no estimate or say how uncertain they are.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "r2r/experiment/capture_resistance.hpp"

using namespace r2r;

namespace {

constexpr double kFs = 100e3, kR = 50.0, kUHold = 6.0;

// An 8 ms window whose last `hold` samples hold kUHold; the current there is i_∞ + a e^{−t/τ}.
struct Window {
  std::vector<double> u, i;
};
Window window(double a, double tau, int hold = 100) {
  Window w{std::vector<double>(800, 12.0), std::vector<double>(800, 0.2)};
  for (int k = 800 - hold; k < 800; ++k) {
    const double t = (k - (800 - hold)) / kFs;
    w.u[k] = kUHold;
    w.i[k] = kUHold / kR + a * std::exp(-t / tau);
  }
  return w;
}

}  // namespace

TEST(CaptureResistance, SettledAndSettlingHoldsGiveTheResistance) {
  const Window settled = window(0.0, 1.6e-3);
  const CaptureResistance s = capture_resistance(settled.u, settled.i, kFs);
  ASSERT_TRUE(s.known) << s.why_not;
  EXPECT_TRUE(s.settled);
  EXPECT_NEAR(s.R, kR, 1e-9);
  // 7 % above i_∞ at the start of a 1 ms hold with τ = 1.6 ms: the current at the window's end is ~3.8 % high
  // (a driver's R̂ taken there is that much low); the extrapolation finds R.
  const Window settling = window(0.07 * kUHold / kR, 1.6e-3);
  EXPECT_LT(kUHold / settling.i.back(), 0.97 * kR);
  const CaptureResistance e = capture_resistance(settling.u, settling.i, kFs);
  ASSERT_TRUE(e.known) << e.why_not;
  EXPECT_FALSE(e.settled);
  EXPECT_NEAR(e.R, kR, 1e-6 * kR);
}

TEST(CaptureResistance, NoEstimateWhereTheTailTellsNothingCertain) {
  // A voltage that changes in every sample (a flux loop's output): no held tail.
  Window loop = window(0.0, 1.6e-3);
  for (std::size_t k = 0; k < loop.u.size(); ++k) loop.u[k] = kUHold + 1e-3 * std::sin(0.3 * static_cast<double>(k));
  EXPECT_FALSE(capture_resistance(loop.u, loop.i, kFs).known);
  // Too short a hold.
  const Window short_hold = window(0.0, 1.6e-3, 12);
  EXPECT_FALSE(capture_resistance(short_hold.u, short_hold.i, kFs).known);
  // A current that rises then falls (an armature's motion in it): no first-order decay.
  Window moving = window(0.0, 1.6e-3);
  for (int k = 700; k < 800; ++k) moving.i[k] += 0.01 * std::sin(3.14159 * (k - 700) / 100.0);
  EXPECT_FALSE(capture_resistance(moving.u, moving.i, kFs).known);
  // A zero hold voltage.
  Window off = window(0.0, 1.6e-3);
  for (int k = 700; k < 800; ++k) off.u[k] = 0.0;
  EXPECT_FALSE(capture_resistance(off.u, off.i, kFs).known);
}

TEST(CaptureResistance, SensorNoiseWidensTheUncertainty) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 0.3e-3);  // 0.3 mA on 0.12 A
  Window w = window(0.0, 1.6e-3);
  for (double& x : w.i) x += n(rng);
  const CaptureResistance c = capture_resistance(w.u, w.i, kFs);
  ASSERT_TRUE(c.known) << c.why_not;
  EXPECT_GT(c.uncertainty, 1e-3) << "4 sigma of a block difference, 0.3 mA/sqrt(12.5) over 0.12 A";
  EXPECT_LE(std::fabs(c.R / kR - 1.0), c.uncertainty);
}
