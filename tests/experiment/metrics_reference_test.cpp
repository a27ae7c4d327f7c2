// The precomputed reference of the metrics gives the very same numbers as the direct computation.
#include <gtest/gtest.h>

#include "r2r/control/flat_controller.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

TEST(MetricsReference, BitIdenticalToComputeMetrics) {
  const Timeline tl;
  const FlatController fc(tl, SupplyLimits{});
  Profile p;
  ASSERT_TRUE(fc.compute(theta_of(Rho::nominal()), &p).ok());
  for (std::uint64_t i = 0; i < 4; ++i) {
    const Rho rho = device_rho(1, i);
    SimulatedRelay plant(rho, tl, PullIn{}, SimOptions{});
    Capture c;
    ASSERT_TRUE(plant.execute(p.u, 1, &c).ok);
    const MetricsReference ref(tl, rho.z_min, rho.z_max, ContactOptions{}.near_gap);
    const OperationMetrics a = compute_metrics(tl, rho, ContactOptions{}, p, c, plant.trace());
    const OperationMetrics b = compute_metrics(ref, p, c, plant.trace());
    EXPECT_EQ(a.nrmse_z, b.nrmse_z);
    EXPECT_EQ(a.J, b.J);
    EXPECT_EQ(a.t_near_error, b.t_near_error);
    EXPECT_EQ(a.v_c, b.v_c);
    EXPECT_TRUE(a.t_c_error == b.t_c_error || (std::isnan(a.t_c_error) && std::isnan(b.t_c_error)));
    EXPECT_GT(a.nrmse_z, 0.0);
  }
}

}  // namespace
}  // namespace r2r
