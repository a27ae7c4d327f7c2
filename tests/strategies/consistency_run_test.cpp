// The consistency verdict (`theta_inconsistent`, adapt/consistency.hpp) through the pipeline on small simulated
// runs: quiet in class (several devices, Nelder–Mead under `stops`), raised on a test plant of a form the
// simulator does not offer (tests/support/out_of_class_plants.hpp: a driver with two poles of 10 µs) where
// Nelder–Mead's θ̂5 compensates the driver, and where ceres with θ10 explains that plant's current at the noise
// floor while the landing is hard (one device of the 11 such in docs/results/robustness/consistency.md); never run
// for R2R-DM, whose θ̂ is chosen for v_c.
#include <gtest/gtest.h>

#include "device_loop.hpp"
#include "support/out_of_class_plants.hpp"

namespace r2r {
namespace {

struct Verdict {
  int raised_ops = 0;      // operations after which it was raised
  double excess = NAN;     // at the end
  int worst = 0;
  bool converged = false;
  bool inadequate = false;  // the J alarm at the end
  double ratio = NAN;       // J/J_noise at the end
  double v_c_share = NAN;   // v_c of the last operation over the device's own 30 V v_c
};

Config consistency_config(std::uint64_t device, const std::string& strategy, bool eddy) {
  Config c = test::device_config(device, Mapping::stops, strategy);
  c.model.eddy = eddy;
  c.adequacy.consistency = true;  // off by default
  return c;
}

Verdict run(const Config& c, const testing::OutOfClass& fx, int operations) {
  testing::OutOfClassRun r(test::device_run(c, test::make_strategy(c)), fx, c.timeline.f_s);
  Verdict v;
  OperationRecord rec;
  for (int k = 0; k < operations; ++k) {
    const StrategyStatus st = r.step(&rec);
    EXPECT_TRUE(st.ok()) << st.message;
    v.raised_ops += r.run().pipeline().consistency().state().inconsistent ? 1 : 0;
  }
  const ConsistencyState& s = r.run().pipeline().consistency().state();
  v.excess = s.excess, v.worst = s.worst, v.converged = s.converged;
  const AdequacyState& a = r.run().pipeline().adequacy().state();
  v.inadequate = a.inadequate, v.ratio = a.ratio;
  v.v_c_share = rec.metrics.v_c / uncontrolled_v_c(c, r.run().rho());
  return v;
}

constexpr int kOperations = 300;

TEST(ConsistencyRun, InClassOnAQuietSensorItIsNotRaised) {
  // Devices 0..3, §3's model and θ10: the largest median deviation is below half its allowance (measured 0.06–0.36
  // of it at K = 300 over devices 0..19).
  for (std::uint64_t d : {0u, 1u, 2u, 3u})
    for (bool eddy : {false, true}) {
      const Verdict v = run(consistency_config(d, "nelder_mead", eddy), {}, kOperations);
      EXPECT_EQ(v.raised_ops, 0) << "device " << d << ", eddy " << eddy;
      EXPECT_LT(v.excess, 0.8) << "device " << d << ", eddy " << eddy;
    }
}

TEST(ConsistencyRun, ATwoPoleDriverIsRaisedWhereThetaFiveCompensatesIt) {
  // Device 4: θ̂5 24 % (§3) and 15 % (θ10) above the held-open θ5, landing at v_c 11–22 % of the uncontrolled;
  // the extra parameter θ10 does not silence it.
  const testing::OutOfClass two_pole{10e-6, 10e-6, 0.0, 0.3, 0.0};
  for (bool eddy : {false, true}) {
    const Verdict v = run(consistency_config(4, "nelder_mead", eddy), two_pole, kOperations);
    EXPECT_GT(v.raised_ops, 100) << "eddy " << eddy;
    EXPECT_GT(v.excess, 1.0) << "eddy " << eddy;
    EXPECT_EQ(v.worst, 5) << "eddy " << eddy;
  }
}

TEST(ConsistencyRun, CeresWithThetaTenAtTheNoiseFloorOnATwoPoleDriverLandsHardAndIsRaised) {
  // The case the verdict is for: the extended model explains the current of a two-pole driver under 1 mA + a
  // 12-bit ADC to J/J_noise 5.5 (the J alarm quiet), while the armature lands at 24 % of the uncontrolled v_c;
  // θ̂5 is 17 % above what the held-open segments show. Device 5 of seed 1: among 20 devices it is the one of 11
  // such landings that the verdict raises (docs/results/robustness/consistency.md).
  Config c = consistency_config(5, "ceres", true);
  c.plant.sensor.current_sigma = 1e-3;
  c.plant.sensor.adc = true;
  const Verdict v = run(c, {10e-6, 10e-6, 0.0, 0.3, 0.0}, 110);
  EXPECT_FALSE(v.inadequate);
  EXPECT_LT(v.ratio, AdequacyOptions{}.factor);
  EXPECT_GT(v.v_c_share, 0.05);
  EXPECT_GT(v.raised_ops, 5);
  EXPECT_EQ(v.worst, 5);
}

TEST(ConsistencyRun, ItDoesNotRunForRDm) {
  const Config c = consistency_config(0, "r2r_dm", false);
  const std::unique_ptr<DeviceRun> r = test::device_run(c, test::make_strategy(c));
  OperationRecord rec;
  for (int k = 0; k < 150; ++k) ASSERT_TRUE(r->step(&rec).ok());
  EXPECT_FALSE(r->pipeline().consistency_enabled());
  EXPECT_FALSE(r->pipeline().consistency().state().inconsistent);
  EXPECT_EQ(r->pipeline().consistency().state().samples, 0);
}

}  // namespace
}  // namespace r2r
