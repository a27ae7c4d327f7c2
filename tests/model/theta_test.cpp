// φ: ρ → θ (case study §3) and its inverse given the stops.
#include <gtest/gtest.h>

#include "r2r/model/device.hpp"
#include "r2r/model/theta.hpp"

namespace r2r {
namespace {

TEST(Theta, NominalValuesFromTheSpec) {
  const Theta th = theta_of(Rho::nominal());
  // Hand-evaluated from the table of §2: k_s/m = 55/1.6e-3, c/m = 2e-5/1.6e-3, k_g²/m = 7670²/1.6e-3.
  EXPECT_DOUBLE_EQ(th(1), 34375.0);
  EXPECT_DOUBLE_EQ(th(2), 0.0125);
  EXPECT_NEAR(th(3), -55.0 * (7670.0 * 0.0181 + 3.88) / 1.6e-3, 1e-6);
  EXPECT_NEAR(th(4), 3.67680625e10, 1.0);
  EXPECT_DOUBLE_EQ(th(5), 1.35);
  EXPECT_DOUBLE_EQ(th(6), 0.0229);
  EXPECT_DOUBLE_EQ(th(7), 50.0);
  EXPECT_NEAR(th(8), 11.55, 1e-12);  // x1_open = R_g0 + k_g z_max
  EXPECT_NEAR(th(9), 3.88, 1e-12);   // x1_closed = R_g0 + k_g z_min
}

TEST(Theta, InverseGivenStopsRecoversEveryRandomDevice) {
  for (std::uint64_t i = 0; i < 200; ++i) {
    const Rho rho = device_rho(7, i);
    const Rho back = rho_of(theta_of(rho), rho.z_min, rho.z_max);
    const auto a = rho.vector(), b = back.vector();
    for (int j = 0; j < Rho::kDrawn; ++j)
      EXPECT_NEAR(b[static_cast<std::size_t>(j)] / a[static_cast<std::size_t>(j)], 1.0, 1e-12)
          << "device " << i << " component " << Rho::names()[static_cast<std::size_t>(j)];
  }
}

TEST(Theta, DefaultAdaptedComponentsPerMapping) {
  EXPECT_EQ(default_adapted(Mapping::paper), (std::vector<int>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(default_adapted(Mapping::stops), (std::vector<int>{1, 2, 3, 4, 5, 6, 8, 9}));
  // The extended model (§11) adds θ10 under either mapping.
  EXPECT_EQ(default_adapted(Mapping::paper, true), (std::vector<int>{1, 2, 3, 4, 5, 6, 10}));
  EXPECT_EQ(default_adapted(Mapping::stops, true), (std::vector<int>{1, 2, 3, 4, 5, 6, 8, 9, 10}));
  EXPECT_EQ(theta_of(Rho::nominal())(10), 0.0);  // ρ has no eddy loop
  EXPECT_STREQ(Theta::names()[9], "theta10");
  Mapping m{};
  EXPECT_TRUE(parse_mapping("stops", &m));
  EXPECT_EQ(m, Mapping::stops);
  EXPECT_FALSE(parse_mapping("Paper", &m));
}

TEST(Theta, ModelOptionsValidateNamingTheKey) {
  ModelOptions m;
  EXPECT_EQ(m.validate(), "");
  m.theta10_nominal = 1e-3;  // an eddy loop assumed without the extended model
  EXPECT_NE(m.validate().find("theta10_nominal: "), std::string::npos) << m.validate();
  m.eddy = true;
  EXPECT_EQ(m.validate(), "");  // 1 unit: inside [0, 4]
  m.theta10_nominal = 5e-3;     // 5 units: outside the bounds it must start in
  EXPECT_NE(m.validate().find("theta10_bounds: must contain the start"), std::string::npos) << m.validate();
  m.theta10_nominal = 0.0;
  m.theta10_scale = 0.0;
  EXPECT_NE(m.validate().find("theta10_scale: "), std::string::npos);
  m.theta10_scale = 1e-3;
  m.theta10_step = -1;
  EXPECT_NE(m.validate().find("theta10_step: "), std::string::npos);
}

}  // namespace
}  // namespace r2r
