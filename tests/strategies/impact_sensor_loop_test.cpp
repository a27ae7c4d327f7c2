// R2R-DM on a plant with the impact sensor of §11.6: the strategy is told only the sensor's reading v̂_c, while
// the records keep the exact v_c as the metric. The readings are recomputed here from the true impacts and the
// impact noise stream of (S, i, operation), so the check does not trust the plant's own arithmetic.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "device_loop.hpp"
#include "r2r/model/noise.hpp"

namespace r2r {
namespace {

TEST(ImpactSensorLoop, DirectMethodIsToldTheReadingNotTheTruth) {
  Config c = test::device_config(2, Mapping::stops, "r2r_dm");
  c.plant.effects.impact_sensor.sigma_r = 0.1;
  c.plant.effects.impact_sensor.sigma_f = 0.01;  // m/s
  ASSERT_TRUE(c.validate().empty());
  std::unique_ptr<DeviceRun> run = test::device_run(c, test::make_strategy(c));
  std::set<double> readings, exact;
  OperationRecord r;
  for (int k = 1; k <= 40; ++k) {
    ASSERT_TRUE(run->step(&r).ok());
    const SimTrace& t = run->last_trace();
    ASSERT_FALSE(t.impacts.empty());
    NoiseStream heard(test::kSeed, 2, static_cast<std::uint64_t>(k), NoiseStream::kImpactSalt);
    double v_hat = NAN, v = NAN;
    for (const Impact& im : t.impacts) {
      const double n1 = heard.normal(), n2 = heard.normal();
      const double reading = im.speed * (1.0 + 0.1 * n1) + 0.01 * std::fabs(n2);
      v_hat = std::isnan(v_hat) ? reading : std::max(v_hat, reading);
      v = std::isnan(v) ? im.speed : std::max(v, im.speed);
    }
    EXPECT_EQ(r.metrics.v_c, v) << "the record keeps the exact v_c, operation " << k;
    if (!r.fallback) readings.insert(v_hat);
    exact.insert(v);
  }
  // R2R-DM's best cost is the smallest value it was told: one of the readings, none of the exact speeds.
  Theta best;
  double cost = NAN;
  ASSERT_TRUE(run->strategy().best(&best, &cost).ok());
  EXPECT_EQ(readings.count(cost), 1u) << cost;
  EXPECT_EQ(exact.count(cost), 0u) << cost;
}

}  // namespace
}  // namespace r2r
