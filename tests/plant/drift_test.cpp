// Drift across operations (§11.3): R_k follows the configured temperature path, the plant's reported R̂ follows
// R_k, and a step change lands at its operation on its component of ρ, nowhere else.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "r2r/model/device.hpp"
#include "r2r/model/drift.hpp"
#include "support/operation.hpp"

namespace r2r {
namespace {

TEST(Drift, StandardTemperaturePathIsThatOfTheCaseStudy) {
  DriftOptions d;
  d.temperature = DriftOptions::standard_temperature_path();
  EXPECT_EQ(d.delta_T(0), 0.0);
  EXPECT_EQ(d.delta_T(1), 0.0);
  EXPECT_NEAR(d.delta_T(100), 40.0 * 99 / 199, 1e-12);  // the ramp 0 → 40 K over operations 1–200
  EXPECT_EQ(d.delta_T(200), 40.0);
  EXPECT_EQ(d.delta_T(300), 40.0);  // held to 400
  EXPECT_EQ(d.delta_T(400), 40.0);
  EXPECT_NEAR(d.delta_T(500), 20.0, 1e-12);  // back to 0 by 600
  EXPECT_EQ(d.delta_T(600), 0.0);
  EXPECT_EQ(d.delta_T(10000), 0.0);
  EXPECT_EQ(d.alpha_cu, 3.93e-3);
  const Rho rho = device_rho(1, 0);
  EXPECT_NEAR(d.at(rho, 200).R, rho.R * (1.0 + 3.93e-3 * 40.0), 1e-12 * rho.R);
  const auto a = d.at(rho, 200).vector(), b = rho.vector();
  for (int j = 0; j < 8; ++j) EXPECT_EQ(a[static_cast<std::size_t>(j)], b[static_cast<std::size_t>(j)]) << j;
}

// The plant's R̂ after each operation is u_hold / i_ss of that operation's coil: it follows R_k.
TEST(Drift, ReportedResistanceFollowsTheTemperature) {
  const Rho rho = device_rho(1, 2);
  SimOptions so;
  so.effects.drift.temperature = {{1, 0.0}, {50, 30.0}, {80, -10.0}};
  SimulatedRelay plant(rho, Timeline{}, PullIn{}, so);
  EXPECT_EQ(plant.power_up_resistance(), rho.R);
  const std::vector<double> hold(800, 12.0);  // V
  Capture c;
  for (std::int64_t k : {1, 20, 50, 65, 80, 200}) {
    ASSERT_TRUE(plant.execute(hold, k, &c).ok);
    const double dT = k <= 50 ? 30.0 * (k - 1) / 49.0 : (k <= 80 ? 30.0 - 40.0 * (k - 50) / 30.0 : -10.0);
    EXPECT_NEAR(c.R_hat, rho.R * (1.0 + 3.93e-3 * dT), 1e-9 * rho.R) << k;
    EXPECT_NEAR(plant.rho_at(k).R, rho.R * (1.0 + 3.93e-3 * dT), 1e-12 * rho.R) << k;
  }
}

// Operation 299 plays the device as built and operation 300 the device with k_s −3 %, bit for bit the plants
// built from those ρ directly.
TEST(Drift, StepChangeLandsAtItsOperationOnItsComponent) {
  const Rho rho = device_rho(1, 1);
  SimOptions so;
  so.effects.drift.steps = {DriftOptions::standard_step()};
  ASSERT_EQ(so.effects.drift.steps[0].component, 1);  // k_s
  Rho weaker = rho;
  weaker.k_s *= 1.0 - 0.03;
  const Theta th = testing::true_theta(rho, Mapping::stops);
  FlatController fc(Timeline{}, SupplyLimits{});
  Profile profile;
  ASSERT_TRUE(fc.compute(th, &profile).ok());
  SimulatedRelay drifting(rho, Timeline{}, PullIn{}, so);
  SimulatedRelay before(rho, Timeline{}, PullIn{}, SimOptions{});
  SimulatedRelay after(weaker, Timeline{}, PullIn{}, SimOptions{});
  Capture c, c_before, c_after;
  for (std::int64_t k : {1, 299, 300, 301, 5000, 299}) {
    ASSERT_TRUE(drifting.execute(profile.u, k, &c).ok);
    SimulatedRelay& ref = k >= 300 ? after : before;
    Capture& cr = k >= 300 ? c_after : c_before;
    ASSERT_TRUE(ref.execute(profile.u, k, &cr).ok);
    for (std::size_t s = 0; s < c.i.size(); ++s) ASSERT_EQ(c.i[s], cr.i[s]) << "operation " << k << " sample " << s;
    EXPECT_EQ(drifting.trace().t_end, ref.trace().t_end) << k;
  }
  EXPECT_EQ(drifting.rho_at(300).k_s, weaker.k_s);
  EXPECT_EQ(drifting.rho_at(300).R, rho.R);
}

TEST(Drift, RejectsNonsense) {
  DriftOptions d;
  d.temperature = {{10, 0.0}, {5, 10.0}};
  EXPECT_NE(d.validate().find("temperature[1]: operations must increase"), std::string::npos) << d.validate();
  d.temperature = {{1, -300.0}};
  EXPECT_NE(d.validate().find("temperature[0]: must be in [-100, 200] K, got -300"), std::string::npos)
      << d.validate();
  d = DriftOptions{};
  d.steps = {{0, 1, 0.1}, {5, 12, 0.1}, {5, 1, 0.0}};
  const std::string v = d.validate();
  EXPECT_NE(v.find("steps[0].operation: must be >= 1, got 0"), std::string::npos) << v;
  EXPECT_NE(v.find("steps[1].parameter"), std::string::npos) << v;
  EXPECT_NE(v.find("steps[2].relative: must not be 0"), std::string::npos) << v;
}

}  // namespace
}  // namespace r2r
