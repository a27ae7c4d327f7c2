// The current sensor and the resistance measurement of the simulated plant (§5, §9).
#include <gtest/gtest.h>

#include <cmath>

#include "support/operation.hpp"

namespace r2r {
namespace {

TEST(Sensor, WhiteNoiseHasTheConfiguredSigmaAndIsReproducible) {
  SimOptions so;
  so.sensor.current_sigma = 2e-3;  // A
  const Rho rho = Rho::nominal();
  const auto a = testing::operate(rho, theta_of(rho), so);
  const auto b = testing::operate(rho, theta_of(rho), so);
  double sum2 = 0;
  for (std::size_t k = 0; k < a.capture.i.size(); ++k) {
    const double e = a.capture.i[k] - a.trace.i[k];
    sum2 += e * e;
    EXPECT_EQ(a.capture.i[k], b.capture.i[k]);
  }
  EXPECT_NEAR(std::sqrt(sum2 / 800), 2e-3, 0.2e-3);  // 800 samples: σ within 10 %
  EXPECT_GT(a.metrics.J, 0.5 * 800 * 4e-6 / 1e5);     // the noise floor of J: N σ² / f_s
}

TEST(Sensor, AdcQuantisesToItsStep) {
  SimOptions so;
  so.sensor.adc = true;  // 12 bits over ±1 A
  const double lsb = 2.0 / 4096;
  const Rho rho = Rho::nominal();
  const auto r = testing::operate(rho, theta_of(rho), so);
  for (std::size_t k = 0; k < r.capture.i.size(); ++k) {
    EXPECT_NEAR(std::remainder(r.capture.i[k], lsb), 0.0, 1e-12);
    EXPECT_LE(std::abs(r.capture.i[k] - r.trace.i[k]), 0.5 * lsb + 1e-12);
  }
  EXPECT_NEAR(r.capture.R_hat, rho.R, rho.R * lsb / 0.3);  // R̂ off by at most the step over the settled current
}

TEST(Sensor, PowerUpResistanceHasItsOwnNoise) {
  SimOptions so;
  so.sensor.resistance_sigma = 0.5;  // Ω
  SimulatedRelay a(Rho::nominal(), Timeline{}, PullIn{}, so);
  EXPECT_NE(a.power_up_resistance(), 50.0);
  EXPECT_NEAR(a.power_up_resistance(), 50.0, 5 * 0.5);
  so.sensor.resistance_sigma = 0.0;
  SimulatedRelay b(Rho::nominal(), Timeline{}, PullIn{}, so);
  EXPECT_EQ(b.power_up_resistance(), 50.0);
}

TEST(Sensor, WithoutImpactSensorTheCaptureSaysSo) {
  SimOptions so;
  so.sensor.impact_sensor = false;
  const Rho rho = Rho::nominal();
  const auto r = testing::operate(rho, theta_of(rho), so);
  EXPECT_FALSE(r.capture.impact_measured);
  EXPECT_TRUE(std::isnan(r.capture.v_c));
  EXPECT_FALSE(std::isnan(r.metrics.v_c));  // ground truth still knows
}

TEST(Sensor, MalformedProfileIsAFaultNotACrash) {
  SimulatedRelay plant(Rho::nominal(), Timeline{}, PullIn{}, SimOptions{});
  Capture c;
  std::vector<double> short_u(10, 1.0);
  EXPECT_FALSE(plant.execute(short_u, 1, &c).ok);
  std::vector<double> nan_u(800, 1.0);
  nan_u[5] = NAN;
  const PlantFault f = plant.execute(nan_u, 1, &c);
  EXPECT_FALSE(f.ok);
  EXPECT_NE(f.reason.find("non-finite"), std::string::npos);
}

}  // namespace
}  // namespace r2r
