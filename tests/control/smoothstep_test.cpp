#include <gtest/gtest.h>

#include "r2r/control/smoothstep.hpp"

namespace r2r {
namespace {

TEST(Smoothstep, RestToRestEndConditions) {
  const auto a = smoothstep(0.0), b = smoothstep(1.0);
  EXPECT_EQ(a[0], 0.0);
  EXPECT_NEAR(b[0], 1.0, 1e-14);
  for (int d = 1; d < 4; ++d) {
    EXPECT_NEAR(a[static_cast<std::size_t>(d)], 0.0, 1e-12) << "derivative " << d << " at 0";
    EXPECT_NEAR(b[static_cast<std::size_t>(d)], 0.0, 1e-9) << "derivative " << d << " at 1";
  }
  EXPECT_NEAR(smoothstep(0.5)[0], 0.5, 1e-15);  // odd symmetry about the midpoint
}

TEST(Smoothstep, DerivativesAgreeWithCentralDifferences) {
  const double h = 1e-6;
  for (double tau = 0.05; tau < 1.0; tau += 0.1) {
    const auto p = smoothstep(tau + h), m = smoothstep(tau - h), c = smoothstep(tau);
    for (std::size_t d = 0; d < 3; ++d) EXPECT_NEAR((p[d] - m[d]) / (2 * h), c[d + 1], 1e-6 * (1 + std::abs(c[d + 1])));
  }
}

TEST(Smoothstep, InverseIsExact) {
  for (double level : {0.01, 0.5, 0.99, 0.999999}) EXPECT_NEAR(smoothstep(smoothstep_inverse(level))[0], level, 1e-14);
}

}  // namespace
}  // namespace r2r
