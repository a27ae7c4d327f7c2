// Counter-based device draws (§8). The expected values below were computed with Python's arbitrary-precision
// integers straight from the formulas of §8, independently of this library.
#include <gtest/gtest.h>

#include "r2r/model/device.hpp"

namespace r2r {
namespace {

TEST(Device, SplitMixMatchesTheKnownFirstOutputForSeedZero) {
  // The first output of SplitMix64 seeded with 0 is the published 0xE220A8397B1DCDAF.
  EXPECT_EQ(splitmix_output(0, 1), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(device_draw(0, 0, 0), 0xE220A8397B1DCDAFULL);
}

struct Row {
  std::uint64_t seed, index, draw0;
  std::array<double, 9> rho;
};

TEST(Device, DrawsReproduceTheIndependentTable) {
  const Row rows[] = {
      {1, 0, 0x910a2dec89025cc1ULL,
       {0.0016106498520275651, 56.351799664944849, 0.018952514983992103, 1.9888718434111545e-05,
        7627.2510255338157, 3.982003024061763, 1.4009420727131632, 0.02295282384185875, 48.927543421984829}},
      {1, 3, 0xb6b9aeef0d2df7abULL,
       {0.0016342033284549222, 52.490615516195213, 0.019000923685491323, 2.0195704346091175e-05,
        7736.4184740752216, 3.8401016715859173, 1.341763208504632, 0.022334995508156721, 50.148786942404492}},
      {42, 9999, 0x669aca887405b4beULL,
       {0.0015841279080678974, 52.503752485298541, 0.018074984598632146, 1.9655998873946319e-05,
        7557.3615628716952, 3.7316596307160603, 1.3892858565936956, 0.022522065354397391, 48.077911621547528}},
  };
  for (const Row& r : rows) {
    EXPECT_EQ(device_draw(r.seed, r.index, 0), r.draw0);
    const auto got = device_rho(r.seed, r.index).vector();
    for (std::size_t j = 0; j < 9; ++j)
      EXPECT_NEAR(got[j], r.rho[j], 1e-15 * std::abs(r.rho[j])) << "seed " << r.seed << " index " << r.index << " j " << j;
  }
}

TEST(Device, OrderOfConstructionDoesNotMatter) {
  const Rho late = device_rho(5, 123);
  for (std::uint64_t i = 0; i < 123; ++i) (void)device_rho(5, i);
  EXPECT_EQ(device_rho(5, 123).vector(), late.vector());
}

TEST(Device, EveryComponentWithinFivePercentOfNominal) {
  const auto nom = Rho::nominal().vector();
  for (std::uint64_t i = 0; i < 1000; ++i) {
    const auto v = device_rho(3, i).vector();
    for (std::size_t j = 0; j < 9; ++j) {
      EXPECT_GE(v[j], nom[j] * 0.95);
      EXPECT_LT(v[j], nom[j] * 1.05);
    }
  }
}

}  // namespace
}  // namespace r2r
