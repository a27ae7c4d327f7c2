// The model-adequacy alarm on small simulated Monte Carlo runs (simulate_device, the record's flag): silent on the
// in-class plant (`stops`) where ceres reaches the noise floor, with sensor noise and without, and on an eddy
// plant with the extended model, whose floor includes the hold floor; raised under
// `paper`, a plant outside the model class (§4), where J converges to a compromise far above the floor.
#include <gtest/gtest.h>

#include "device_loop.hpp"
#include "r2r/experiment/device_record.hpp"

namespace r2r {
namespace {

// Operations after which the record's flag says raised, over a run of `operations`.
int flagged(const Config& config, std::uint64_t index, int operations) {
  DeviceJob job;
  job.config = &config;
  job.plugin = &test::plugin(config.strategy.id);
  job.spec = &config.strategy;
  job.seed = test::kSeed;
  job.layout = record_layout(config, config.strategy, operations);
  DeviceRecord record;
  const std::string error = simulate_device(job, index, &record);
  EXPECT_EQ(error, "");
  int n = 0;
  for (std::uint8_t f : record.flags) n += (f & record_flag::kModelInadequate) ? 1 : 0;
  return n;
}

Config short_alarm(Config c) {
  c.adequacy.warmup = 15;  // small runs: ceres is at its floor after a few operations
  c.adequacy.window = 10;
  return c;
}

TEST(AdequacyRun, CeresInClassNeverRaisesIt) {
  // Device 3 of seed 1 (configs/stops.yaml): 30 operations, the alarm judging operations 16..30.
  const Config plain = short_alarm(test::device_config(3, Mapping::stops, "ceres"));
  EXPECT_EQ(flagged(plain, 3, 30), 0) << "no sensor noise (the numerical floor)";
  Config noisy = plain;
  noisy.plant.sensor.current_sigma = 0.5e-3;  // the paper-noise sensor: σ = 0.5 mA, 12-bit ADC over ±1 A
  noisy.plant.sensor.adc = true;
  EXPECT_EQ(flagged(noisy, 3, 30), 0) << "paper-noise sensor";
}

TEST(AdequacyRun, CeresWithTheExtendedModelOnAnEddyPlantNeverRaisesIt) {
  // The extended model describes the eddy plant exactly, but its J floor is not the §3 one: the hold floor grows
  // as θ10² (9e-11 A²·s at ε = 0.05, 90× the numerical floor). The alarm adds it to J_noise; without it every
  // one of these operations would be called inadequate. No sensor noise; ε = 0.1, the largest of the sweep.
  for (std::uint64_t d : {0u, 3u}) {
    Config c = short_alarm(test::device_config(d, Mapping::stops, "ceres"));
    c.model.eddy = true;
    c.plant.effects.dynamics.eddy_epsilon = 0.1;
    EXPECT_EQ(flagged(c, d, 30), 0) << "device " << d;
    c.model.eddy = false;  // §3's model on the same plant: the alarm's job
    EXPECT_GT(flagged(c, d, 30), 10) << "device " << d;
  }
}

TEST(AdequacyRun, PaperMappingIsOutsideTheModelClassAndRaisesIt) {
  // Under `paper` the stops are not adapted: J stays ~1e-9 A²·s against a floor of 1e-12 (no sensor noise).
  for (std::uint64_t i : {0u, 3u}) {
    const Config c = short_alarm(test::device_config(i, Mapping::paper, "nelder_mead"));
    EXPECT_GT(flagged(c, i, 40), 0) << "device " << i;
  }
}

}  // namespace
}  // namespace r2r
