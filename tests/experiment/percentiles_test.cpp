// Hyndman–Fan type 7 percentiles with NaN ranked as +∞ (case study §9).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "r2r/experiment/percentiles.hpp"

namespace r2r {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Percentiles, Type7OnAKnownSample) {
  // x = 1..10 in scrambled order. Type 7 (numpy.percentile(x, p), method 'linear'): h = (n − 1) p = 9 p,
  //   p10: h = 0.9  → x1 + 0.9 (x2 − x1) = 1.9        p25: h = 2.25 → 3 + 0.25 = 3.25
  //   p50: h = 4.5  → 5.5                            p75: h = 6.75 → 7.75      p90: h = 8.1 → 9.1
  const std::vector<double> x{7, 3, 10, 1, 5, 9, 2, 8, 4, 6};
  std::vector<double> scratch;
  const Percentiles p = percentiles(x, &scratch);
  EXPECT_NEAR(p[0], 1.9, 1e-12);
  EXPECT_NEAR(p[1], 3.25, 1e-12);
  EXPECT_NEAR(p[2], 5.5, 1e-12);
  EXPECT_NEAR(p[3], 7.75, 1e-12);
  EXPECT_NEAR(p[4], 9.1, 1e-12);
}

TEST(Percentiles, UnevenSampleByHand) {
  // {0.5, 2, 4, 16, 100}: h = 4 p → p10: 0.4 → 0.5 + 0.4·1.5 = 1.1; p25: 1 → 2; p50: 2 → 4;
  // p75: 3 → 16; p90: 3.6 → 16 + 0.6·84 = 66.4 (numpy gives the same).
  std::vector<double> scratch;
  const Percentiles p = percentiles(std::vector<double>{100, 16, 0.5, 4, 2}, &scratch);
  EXPECT_NEAR(p[0], 1.1, 1e-12);
  EXPECT_DOUBLE_EQ(p[1], 2.0);
  EXPECT_DOUBLE_EQ(p[2], 4.0);
  EXPECT_DOUBLE_EQ(p[3], 16.0);
  EXPECT_NEAR(p[4], 66.4, 1e-12);
}

TEST(Percentiles, NaNRanksAsPlusInfinity) {
  // {1, 2, 3, NaN, NaN} sorts as {1, 2, 3, ∞, ∞}: h = 4 p → p10 = 1.4, p25 = 2, p50 = 3,
  // p75: h = 3 → x3 = ∞ exactly; p90: between ∞ and ∞ → ∞ (never NaN).
  std::vector<double> scratch;
  const Percentiles p = percentiles(std::vector<double>{kNaN, 3, 1, kNaN, 2}, &scratch);
  EXPECT_NEAR(p[0], 1.4, 1e-12);
  EXPECT_DOUBLE_EQ(p[1], 2.0);
  EXPECT_DOUBLE_EQ(p[2], 3.0);
  EXPECT_EQ(p[3], kInf);
  EXPECT_EQ(p[4], kInf);
  // One NaN among 10: p90 interpolates between x9 = 9 and ∞ → ∞; p75 is still finite.
  const Percentiles q = percentiles(std::vector<double>{1, 2, 3, 4, 5, 6, 7, 8, 9, kNaN}, &scratch);
  EXPECT_NEAR(q[3], 7.75, 1e-12);
  EXPECT_EQ(q[4], kInf);
  // Dropping the NaN instead would have given p90 = 8.2: the failure widens the band instead of vanishing.
}

TEST(Percentiles, EdgeCases) {
  std::vector<double> scratch;
  const Percentiles one = percentiles(std::vector<double>{4.2}, &scratch);
  for (double v : one) EXPECT_DOUBLE_EQ(v, 4.2);
  const Percentiles none = percentiles(std::vector<double>{}, &scratch);
  for (double v : none) EXPECT_TRUE(std::isnan(v));
  const Percentiles all_nan = percentiles(std::vector<double>{kNaN, kNaN}, &scratch);
  for (double v : all_nan) EXPECT_EQ(v, kInf);
  EXPECT_DOUBLE_EQ(quantile_type7(std::vector<double>{1, 2}, 1.0), 2.0);
  EXPECT_DOUBLE_EQ(quantile_type7(std::vector<double>{1, 2}, 0.0), 1.0);
}

TEST(Percentiles, SelectionEqualsSortingAndIgnoresOrder) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> scratch;
  for (int n : {2, 3, 7, 100, 1001}) {
    std::vector<double> x(static_cast<std::size_t>(n));
    for (double& v : x) v = u(rng);
    x[static_cast<std::size_t>(n / 2)] = kNaN;
    std::vector<double> sorted = x;
    for (double& v : sorted)
      if (std::isnan(v)) v = kInf;
    std::sort(sorted.begin(), sorted.end());
    const Percentiles p = percentiles(x, &scratch);
    for (std::size_t l = 0; l < kPercentileLevels.size(); ++l)
      EXPECT_EQ(p[l], quantile_type7(sorted, kPercentileLevels[l])) << "n " << n << " level " << l;
    std::shuffle(x.begin(), x.end(), rng);
    EXPECT_EQ(percentiles(x, &scratch), p) << "n " << n;
  }
}

}  // namespace
}  // namespace r2r
