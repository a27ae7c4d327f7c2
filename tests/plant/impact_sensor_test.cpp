// The impact sensor (§11.6): the capture (what a strategy such as R2R-DM is told) carries the readings
// v (1 + σ_r n₁) + σ_f |n₂| of the impacts, drawn from the impact stream of (S, i, operation); the ground truth
// and the metrics keep the exact v_c; the current noise draws do not move.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "r2r/model/device.hpp"
#include "r2r/model/noise.hpp"
#include "support/operation.hpp"

namespace r2r {
namespace {

SimOptions keyed_options() {
  SimOptions so;
  so.noise_seed = 1;
  so.device_index = 4;
  so.contact.restitution = 0.3;          // several impacts: the largest and the first differ
  so.sensor.current_sigma = 1e-3;        // A: a current noise stream that must not move
  return so;
}

TEST(ImpactSensor, CaptureCarriesTheReadingsAndTheMetricsTheExactSpeed) {
  const Rho rho = device_rho(1, 4);
  const Theta th = theta_of(Rho::nominal());  // paper-like: lands with a few % of the 30 V speed, bounces
  SimOptions exact = keyed_options();
  SimOptions heard = exact;
  heard.effects.impact_sensor.sigma_r = 0.1;
  heard.effects.impact_sensor.sigma_f = 0.01;  // m/s
  const auto a = testing::operate(rho, th, exact), b = testing::operate(rho, th, heard);
  ASSERT_GE(b.trace.impacts.size(), 2u);

  // The readings, recomputed from the impact stream of (1, 4, operation 1) and the true impacts.
  NoiseStream stream(1, 4, 1, NoiseStream::kImpactSalt);
  double largest = NAN, first = NAN;
  for (std::size_t j = 0; j < b.trace.impacts.size(); ++j) {
    const double n1 = stream.normal(), n2 = stream.normal();
    const double v = b.trace.impacts[j].speed * (1.0 + 0.1 * n1) + 0.01 * std::fabs(n2);
    if (j == 0) first = v;
    largest = std::isnan(largest) ? v : std::max(largest, v);
  }
  EXPECT_EQ(b.capture.v_c, largest);
  EXPECT_EQ(b.capture.v_c_first, first);
  EXPECT_NE(b.capture.v_c, b.metrics.v_c);
  // The exact speed stays the metric, the same as without the sensor; so does everything else.
  EXPECT_EQ(b.metrics.v_c, a.metrics.v_c);
  EXPECT_EQ(a.capture.v_c, a.metrics.v_c);
  for (std::size_t k = 0; k < a.capture.i.size(); ++k) ASSERT_EQ(a.capture.i[k], b.capture.i[k]) << k;
  EXPECT_EQ(a.capture.R_hat, b.capture.R_hat);
}

// Over many operations the readings of the first impact have the sensor's statistics: mean v + σ_f √(2/π), variance
// σ_r² v² + σ_f² (1 − 2/π), for the same true impact (a plant without noise plays the same operation).
TEST(ImpactSensor, ReadingsHaveTheConfiguredStatistics) {
  const Rho rho = device_rho(1, 4);
  SimOptions so;
  so.noise_seed = 1;
  so.device_index = 4;
  so.effects.impact_sensor.sigma_r = 0.1;
  so.effects.impact_sensor.sigma_f = 0.01;
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile profile;
  ASSERT_TRUE(fc.compute(theta_of(Rho::nominal()), &profile).ok());
  SimulatedRelay plant(rho, Timeline{}, PullIn{}, so);
  Capture c;
  constexpr int n = 2000;
  double sum = 0, sum2 = 0, v = 0;
  for (int k = 1; k <= n; ++k) {
    ASSERT_TRUE(plant.execute(profile.u, k, &c).ok);
    ASSERT_GE(plant.trace().impacts.size(), 1u);
    v = plant.trace().impacts[0].speed;  // the same every operation: the plant itself is noise-free
    sum += c.v_c_first;
    sum2 += c.v_c_first * c.v_c_first;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  const double sd_expected = std::sqrt(0.01 * v * v + 1e-4 * (1.0 - 2.0 / M_PI));
  EXPECT_NEAR(mean, v + 0.01 * std::sqrt(2.0 / M_PI), 4.0 * sd_expected / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(var), sd_expected, 0.1 * sd_expected);
}

TEST(ImpactSensor, NeedsAnImpactSensor) {
  SimOptions so;
  so.sensor.impact_sensor = false;
  so.effects.impact_sensor.sigma_r = 0.1;
  EXPECT_NE(so.validate().find("effects.impact_sensor: a noisy impact sensor needs"), std::string::npos)
      << so.validate();
}

}  // namespace
}  // namespace r2r
