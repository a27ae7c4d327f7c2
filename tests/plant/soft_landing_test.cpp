// The controller on the physical plant (§2–§6): the nominal soft landing, exact models under `stops`, the
// uncontrolled 30 V activation and the pull-in guarantee.
#include <gtest/gtest.h>

#include "r2r/model/device.hpp"
#include "support/operation.hpp"

namespace r2r {
namespace {

using testing::operate;
using testing::play;

class BothIntegrators : public ::testing::TestWithParam<Integrator> {};

TEST_P(BothIntegrators, NominalDeviceWithNominalModelLandsSoftlyAndOnTime) {
  const Rho rho = Rho::nominal();
  const auto r = operate(rho, theta_of(rho), testing::with_integrator(GetParam()));
  const OperationMetrics& m = r.metrics;
  EXPECT_LT(m.nrmse_z, 1e-3);
  EXPECT_LE(std::abs(m.t_c_error), 0.25e-3);     // s
  EXPECT_LE(std::abs(m.t_near_error), 20e-6);    // s
  EXPECT_LT(m.v_c, 10e-3);                       // m/s
  EXPECT_LT(m.J, 1e-10);                         // A²·s
  EXPECT_TRUE(m.closed_in_window);
  EXPECT_FALSE(m.failure);
  EXPECT_EQ(m.bounces, 0);
  EXPECT_EQ(m.clipped_samples, 0);
  EXPECT_NEAR(m.R_hat, rho.R, 1e-9);  // Ω; noise-free sensor: the settled current gives R
}

TEST_P(BothIntegrators, UncontrolledThirtyVoltActivationSlamsClosedInAboutThreeMilliseconds) {
  const Rho rho = Rho::nominal();
  const auto r = play(rho, std::vector<double>(800, 30.0), testing::with_integrator(GetParam()));
  // §2: "a constant 30 V activation slams the armature closed in about 3 ms at roughly 1 m/s".
  EXPECT_GT(r.metrics.v_c, 0.8);
  EXPECT_LT(r.metrics.v_c, 1.2);
  EXPECT_GT(r.metrics.t_c, 2.5e-3);
  EXPECT_LT(r.metrics.t_c, 3.5e-3);
  EXPECT_EQ(r.metrics.impacts, 1);
  EXPECT_TRUE(r.metrics.closed_in_window);
}

INSTANTIATE_TEST_SUITE_P(Plant, BothIntegrators, ::testing::Values(Integrator::fast, Integrator::cvode),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(SoftLanding, ExactModelUnderStopsTracksOnTwentySeededDevices) {
  int unclipped = 0;
  for (std::uint64_t i = 0; i < 20; ++i) {
    const Rho rho = device_rho(1, i);
    const auto r = operate(rho, testing::true_theta(rho, Mapping::stops));
    if (r.metrics.clipped_samples > 0) continue;  // §4: "up to supply clipping"
    ++unclipped;
    EXPECT_LT(r.metrics.nrmse_z, 1e-3) << "device " << i;
    EXPECT_LT(r.metrics.J, 1e-10) << "device " << i;
  }
  EXPECT_GE(unclipped, 15);  // clipping at ±48 V is the exception, not the rule
}

TEST(SoftLanding, NominalModelUnderPaperMappingTracksWorseOnRandomDevices) {
  // §4: with the paper's fixed stop coordinates even θ̂ = θ tracks poorly on random devices.
  double worst = 0;
  for (std::uint64_t i = 0; i < 10; ++i) {
    const Rho rho = device_rho(1, i);
    worst = std::max(worst, operate(rho, testing::true_theta(rho, Mapping::paper)).metrics.nrmse_z);
  }
  EXPECT_GT(worst, 1e-2);
}

TEST(PullIn, ProfileThatNeverClosesIsFollowedByTheRatedVoltage) {
  const auto r = play(Rho::nominal(), std::vector<double>(800, 0.0));
  EXPECT_FALSE(r.metrics.closed_in_window);
  EXPECT_FALSE(r.metrics.failure);
  EXPECT_GT(r.trace.pull_in_duration, 2e-3);
  EXPECT_LT(r.trace.pull_in_duration, 20e-3);
  EXPECT_GT(r.metrics.v_c, 0.5);  // the guarantee slams it shut
  EXPECT_GT(r.metrics.t_c, 8e-3);
  EXPECT_TRUE(std::isnan(r.metrics.t_near_error) == false);
}

TEST(PullIn, WithoutEnoughVoltageTheOperationIsAFailure) {
  PullIn weak;
  weak.rated_voltage = 5.0;  // steady current 0.1 A cannot overcome the spring
  const auto r = play(Rho::nominal(), std::vector<double>(800, 0.0), {}, {}, weak);
  EXPECT_TRUE(r.metrics.failure);
  EXPECT_NEAR(r.trace.pull_in_duration, 20e-3, 1e-9);
  EXPECT_TRUE(std::isnan(r.metrics.v_c));
  EXPECT_TRUE(std::isnan(r.metrics.t_c));
}

}  // namespace
}  // namespace r2r
