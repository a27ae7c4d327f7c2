// save_state/load_state on real operations (the conformance suite uses synthetic ones): a strategy restored
// mid-run on the simulated device asks, operation after operation, exactly what the original asks when both are
// told the same operations. For ceres the state carries the data window and the last fit; for subspace the basis,
// the simplex and the R̂ its model device uses.
#include <cstring>

#include "device_loop.hpp"
#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

void expect_restored_run_matches(const Config& c, int before, int after) {
  SimulatedRelay plant(c.device.resolve(), c.timeline, c.pull_in, c.plant);
  OperationCycle cycle_a(c.timeline, c.supply), cycle_b(c.timeline, c.supply);
  StrategyInstance original = test::make_strategy(c);
  PlannedOperation planned_a, planned_b;
  planned_a.profile.resize(c.timeline.samples());
  planned_b.profile.resize(c.timeline.samples());
  Capture capture;
  double R_hat = plant.power_up_resistance();
  std::int64_t op = 0;
  const auto operate = [&](const PlannedOperation& planned) {
    ASSERT_TRUE(plant.execute(planned.profile.u, op, &capture).ok);
    if (std::isfinite(capture.R_hat)) R_hat = capture.R_hat;
  };
  for (int k = 0; k < before; ++k) {
    ++op;
    ASSERT_TRUE(cycle_a.plan(original, R_hat, op, &planned_a).ok());
    operate(planned_a);
    ASSERT_TRUE(cycle_a.observe(original, planned_a, capture, read_closed(planned_a, capture, c.timeline.f_s)).ok());
  }
  std::string state;
  ASSERT_TRUE(original.save_state(&state).ok());
  StrategyInstance copy = test::make_strategy(c);
  const StrategyStatus loaded = copy.load_state(state);
  ASSERT_TRUE(loaded.ok()) << loaded.message;
  cycle_b.set_last_used(cycle_a.last_used());
  for (int k = 0; k < after; ++k) {
    ++op;
    ASSERT_TRUE(cycle_a.plan(original, R_hat, op, &planned_a).ok());
    ASSERT_TRUE(cycle_b.plan(copy, R_hat, op, &planned_b).ok());
    ASSERT_EQ(std::memcmp(planned_a.asked.v.data(), planned_b.asked.v.data(), sizeof planned_a.asked.v), 0)
        << c.strategy.id << ": operation " << op << " after a restore at " << before;
    operate(planned_a);
    const ClosedDetection closed = read_closed(planned_a, capture, c.timeline.f_s);
    ASSERT_TRUE(cycle_a.observe(original, planned_a, capture, closed).ok());
    ASSERT_TRUE(cycle_b.observe(copy, planned_b, capture, closed).ok());
  }
}

TEST(RestoreInLoop, CeresAsksWhatTheOriginalAsks) {
  expect_restored_run_matches(test::device_config(0, Mapping::stops, "ceres", "window: 2\n"), 1, 4);
  expect_restored_run_matches(test::device_config(3, Mapping::paper, "ceres"), 3, 3);
  // The twin's solution is part of the state: restored before and after the first twin solve.
  expect_restored_run_matches(test::device_config(1, Mapping::paper, "ceres", "propose: twin\n"), 1, 3);
  expect_restored_run_matches(test::device_config(1, Mapping::paper, "ceres", "propose: twin\n"), 3, 3);
  // The restarts' reference (the lowest residual reached) and back-off are part of the state: device 147 of seed 1
  // restarts its fit at operation 2, device 193 after its refused fit of operation 2.
  expect_restored_run_matches(test::device_config(147, Mapping::stops, "ceres"), 1, 3);
  expect_restored_run_matches(test::device_config(193, Mapping::stops, "ceres"), 2, 3);
}

TEST(RestoreInLoop, SubspaceAsksWhatTheOriginalAsks) {
  // Across basis refreshes (every 10 operations here).
  expect_restored_run_matches(test::device_config(0, Mapping::stops, "subspace", "refresh_every: 10\n"), 7, 15);
}

}  // namespace
}  // namespace r2r
