// Counter-based noise streams: reproducible per (seed, device, operation), distinct otherwise, standard normal.
#include <gtest/gtest.h>

#include <cmath>

#include "r2r/model/noise.hpp"

namespace r2r {
namespace {

TEST(Noise, SameKeySameStreamDifferentKeyDifferentStream) {
  NoiseStream a(1, 2, 3), b(1, 2, 3), c(1, 2, 4), d(1, 3, 3);
  for (int k = 0; k < 10; ++k) {
    const double x = a.normal();
    EXPECT_EQ(x, b.normal());
    EXPECT_NE(x, c.normal());
    EXPECT_NE(x, d.normal());
  }
}

TEST(Noise, NormalHasZeroMeanUnitVariance) {
  NoiseStream s(9, 0, 1);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int k = 0; k < n; ++k) {
    const double x = s.normal();
    ASSERT_TRUE(std::isfinite(x));
    sum += x, sum2 += x * x;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(n));  // 5 standard errors
  EXPECT_NEAR(var, 1.0, 0.02);
}

}  // namespace
}  // namespace r2r
