// The held-segment check's verdict (adapt/held_adequacy.hpp) on constructed sequences: raised on a median F above
// the factor over a full window, or on θ̂ beyond its allowance for a run while J claims the floor; never in the
// warm-up, never on non-finite evidence; cleared after a run with neither.
#include <gtest/gtest.h>

#include <cmath>
#include <string_view>

#include "r2r/adapt/held_adequacy.hpp"
#include "r2r/model/device.hpp"

namespace r2r {
namespace {

AdequacyOptions options() {
  AdequacyOptions o;
  o.held = true;
  o.warmup = 10;
  o.held_run = 5;
  return o;  // held_factor 4, held_theta_floor 0.05, held_spreads 3
}

HeldComparison comparison(double F) {
  HeldComparison c;
  c.known = std::isfinite(F);
  c.F = F;
  return c;
}

const Theta kHeld = theta_of(Rho::nominal());
const std::array<double, 3> kHeldValues{kHeld(5), kHeld(6), kHeld(8)};
const std::array<double, 3> kNoSpread{0.0, 0.0, 0.0};

TEST(HeldAdequacy, AMedianFAboveTheFactorRaisesItAfterTheWarmUpAndClearsAfterARunWithout) {
  HeldAdequacyMonitor m(options());
  std::int64_t op = 0;
  for (; op < 10; ++op) EXPECT_FALSE(m.observe(op + 1, comparison(50.0), kHeld, kHeldValues, kNoSpread, false).unexplained);
  const HeldAdequacyState& s = m.observe(++op, comparison(50.0), kHeld, kHeldValues, kNoSpread, false);
  EXPECT_TRUE(s.unexplained && s.raised);
  EXPECT_EQ(s.since, 11);
  EXPECT_EQ(std::string_view(s.evidence), "dynamics");
  // Two low F do not move the median of five.
  for (int k = 0; k < 2; ++k) EXPECT_TRUE(m.observe(++op, comparison(0.5), kHeld, kHeldValues, kNoSpread, false).unexplained);
  // Cleared once the median is low and held_run operations had neither evidence.
  int cleared_at = 0;
  for (int k = 0; k < 10 && cleared_at == 0; ++k)
    if (m.observe(++op, comparison(0.5), kHeld, kHeldValues, kNoSpread, false).cleared) cleared_at = static_cast<int>(op);
  EXPECT_GT(cleared_at, 0);
  EXPECT_FALSE(m.state().unexplained);
  EXPECT_EQ(m.state().since, 0);
}

TEST(HeldAdequacy, ThetaBeyondItsAllowanceCountsOnlyWhileJClaimsTheFloor) {
  Theta played = kHeld;
  played(8) *= 1.08;  // 8 % off the held-open θ8, allowance 5 %
  HeldAdequacyMonitor m(options());
  std::int64_t op = 0;
  for (; op < 30; ++op) m.observe(op + 1, comparison(1.0), played, kHeldValues, kNoSpread, false);
  EXPECT_FALSE(m.state().unexplained) << "the J alarm (or convergence) speaks for these";
  int raised_at = 0;
  for (int k = 0; k < 10 && raised_at == 0; ++k)
    if (m.observe(++op, comparison(1.0), played, kHeldValues, kNoSpread, true).raised) raised_at = k + 1;
  EXPECT_EQ(raised_at, 5);
  EXPECT_EQ(std::string_view(m.state().evidence), "compensation");
  EXPECT_NEAR(m.state().deviation[2], 0.08, 1e-12);
  // A spread of the held-open estimates widens the allowance: 3 × 3 % > 8 %.
  HeldAdequacyMonitor w(options());
  const std::array<double, 3> spread{0.0, 0.0, 0.03 * kHeld(8)};
  for (op = 0; op < 40; ++op) w.observe(op + 1, comparison(1.0), played, kHeldValues, spread, true);
  EXPECT_FALSE(w.state().unexplained);
}

TEST(HeldAdequacy, NonFiniteEvidenceIsNeverCounted) {
  HeldAdequacyMonitor m(options());
  Theta nan_theta = kHeld;
  nan_theta(5) = std::nan("");
  for (std::int64_t op = 1; op <= 40; ++op) {
    const HeldAdequacyState& s = m.observe(op, comparison(std::nan("")), nan_theta, kHeldValues, kNoSpread, true);
    EXPECT_FALSE(s.unexplained);
  }
  EXPECT_EQ(m.state().judged, 0);
  EXPECT_TRUE(std::isnan(m.state().F_median));
}

TEST(HeldAdequacy, TheOptionsAreChecked) {
  AdequacyOptions o;
  EXPECT_EQ(o.validate(), "");
  o.held_order = 4;
  o.held_factor = 0.0;
  o.held_noise = -1.0;
  o.held_run = 0;
  const std::string e = o.validate();
  for (const char* key : {"held_order", "held_factor", "held_noise", "held_run"})
    EXPECT_NE(e.find(std::string(key) + ": "), std::string::npos) << key << " in " << e;
}

}  // namespace
}  // namespace r2r
