// One work unit of the Monte Carlo: reproducible anywhere, and recording what DeviceRun performed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <span>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"
#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

StrategyPlugin plugin(const char* id) {
  PluginLoad found = find_strategy(id, {R2R_TEST_PLUGIN_DIR});
  EXPECT_TRUE(found.ok()) << found.error.message;
  return *found.plugin;
}

// What the strategy is told about the armature is read off the current (§11 item 4), not the plant's flag: a
// profile that leaves the armature at the open stop, and the landing profile, each with the plant's flag forged
// to the opposite; a capture without R̂ gives no verdict.
TEST(OperationCycle, TheStrategyIsToldTheClosedDetectorsVerdictNotThePlantsFlag) {
  const Rho rho = device_rho(1, 3);
  const Timeline tl;
  OperationCycle cycle(tl, SupplyLimits{});
  PlannedOperation planned;
  planned.used = theta_of(rho);
  planned.profile.resize(tl.samples());
  ASSERT_TRUE(cycle.controller().compute(planned.used, &planned.profile).ok());
  PullIn window_only;
  window_only.max_duration = 0.0;
  for (double gain : {1.0, 0.5}) {
    Profile played = planned.profile;
    for (double& u : played.u) u *= gain;
    PlannedOperation p = planned;
    p.profile = played;
    SimulatedRelay plant(rho, tl, window_only, SimOptions{});
    Capture c;
    ASSERT_TRUE(plant.execute(played.u, 1, &c).ok);
    const bool truth = plant.trace().closed_in_window;
    EXPECT_EQ(truth, gain == 1.0);  // the landing profile is held closed at t_f, the half one never leaves
    c.closed_known = true;
    c.closed = !truth;  // a plant that reports the wrong thing
    const Observation obs = cycle.observation(p, c, read_closed(p, c, tl.f_s));
    EXPECT_TRUE(obs.closed_known) << "gain " << gain;
    EXPECT_EQ(obs.closed_in_window, truth) << "gain " << gain;
    c.R_hat = std::nan("");
    EXPECT_FALSE(cycle.observation(p, c, read_closed(p, c, tl.f_s)).closed_known) << "no R̂, no verdict";
  }
}

TEST(DeviceSimulation, DevicesAreTheSeededDrawsWithTheConfigStops) {
  Config c;
  c.device.rho.z_max = 1.2e-3;
  const Rho r = montecarlo_device(c, 5, 17);
  Rho nominal = Rho::nominal();
  nominal.z_max = 1.2e-3;
  EXPECT_EQ(r.vector(), device_rho(5, 17, nominal).vector());
  EXPECT_EQ(r.z_max, 1.2e-3);
  EXPECT_NE(montecarlo_strategy_seed(5, 17), montecarlo_strategy_seed(5, 18));
  EXPECT_EQ(montecarlo_strategy_seed(5, 17), montecarlo_strategy_seed(5, 17));
}

TEST(DeviceSimulation, RecordsWhatDeviceRunPerformedAndIsReproducible) {
  Config c;
  StrategySpec spec;  // nelder_mead
  const StrategyPlugin p = plugin("nelder_mead");
  constexpr int K = 25;
  const DeviceJob job{&c, &p, &spec, 3, record_layout(c, spec, K)};
  EXPECT_EQ(job.layout.adapted, (std::vector<int>{1, 2, 3, 4, 5, 6}));
  DeviceRecord a, b;
  std::atomic<std::int64_t> ops{0};
  ASSERT_EQ(simulate_device(job, 4, &a, &ops), "");
  EXPECT_EQ(ops.load(), K);
  ASSERT_EQ(simulate_device(job, 4, &b), "");
  EXPECT_EQ(a.values.size(), static_cast<std::size_t>(K * job.layout.fields()));
  // Bit for bit the same (NaN compares by its bits here).
  EXPECT_EQ(std::memcmp(a.values.data(), b.values.data(), a.values.size() * sizeof(float)), 0);
  EXPECT_EQ(a.z_last, b.z_last);
  EXPECT_EQ(a.flags, b.flags);

  // The same device by hand through DeviceRun.
  const Rho rho = montecarlo_device(c, 3, 4);
  EXPECT_EQ(a.theta_true.v, theta_of(rho).v);
  StrategyCreate made = StrategyInstance::create(p, strategy_problem(c, spec, montecarlo_strategy_seed(3, 4)));
  ASSERT_TRUE(made.ok());
  DeviceRun run(c, rho, 3, 4, std::move(*made.instance));
  OperationRecord op;
  for (int k = 0; k < K; ++k) {
    ASSERT_TRUE(run.step(&op).ok());
    EXPECT_EQ(a.value(job.layout, k, kFieldNrmseZ), static_cast<float>(op.metrics.nrmse_z)) << k;
    EXPECT_EQ(a.value(job.layout, k, kFieldJ), static_cast<float>(op.metrics.J)) << k;
    EXPECT_EQ(a.value(job.layout, k, job.layout.theta_field(3)), static_cast<float>(op.theta_used(4) / a.theta_true(4)));
    EXPECT_EQ((a.flags[static_cast<std::size_t>(k)] & record_flag::kClosedInWindow) != 0, op.metrics.closed_in_window);
  }
  EXPECT_EQ(a.z_last[400], static_cast<float>(run.last_trace().z[400]));
  // The uncontrolled activation slams the device shut at about 1 m/s (§2).
  EXPECT_GT(a.v_c_uncontrolled, 0.7);
  EXPECT_LT(a.v_c_uncontrolled, 1.3);
}

TEST(DeviceSimulation, AStrategyThatCannotStartIsReported) {
  Config c;
  StrategySpec spec;
  spec.options_yaml = "no_such_option: 1\n";
  const StrategyPlugin p = plugin("nelder_mead");
  const DeviceJob job{&c, &p, &spec, 1, record_layout(c, spec, 3)};
  DeviceRecord r;
  const std::string e = simulate_device(job, 9, &r);
  EXPECT_NE(e.find("device 9"), std::string::npos) << e;
  EXPECT_NE(e.find("no_such_option"), std::string::npos) << e;
}

// Devices simulated together (their plants in the lanes of RelayBatch) get exactly the records of each one
// alone, over the adaptation's early operations (wild asks: bounces, pull-ins, fallbacks) and after, under both
// mappings and with R2R-DM, a batch of 8 lanes and a partial one.
TEST(DeviceSimulation, DevicesInLockStepGetTheRecordsOfEachAlone) {
  for (const char* id : {"nelder_mead", "r2r_dm"}) {
    for (Mapping mapping : {Mapping::paper, Mapping::stops}) {
      Config c;
      c.mapping = mapping;
      StrategySpec spec;
      spec.id = id;
      const StrategyPlugin p = plugin(id);
      constexpr int K = 30;
      const DeviceJob job{&c, &p, &spec, 5, record_layout(c, spec, K)};
      const std::vector<std::uint64_t> devices{0, 3, 4, 7, 8, 9, 12, 20, 21, 22, 40};
      std::vector<DeviceRecord> together(devices.size()), alone(devices.size());
      std::vector<DeviceRecord*> out;
      for (DeviceRecord& r : together) out.push_back(&r);
      std::atomic<std::int64_t> ops{0};
      ASSERT_EQ(simulate_devices(job, std::span(devices).first(8), std::span(out).first(8), &ops), "");
      ASSERT_EQ(simulate_devices(job, std::span(devices).subspan(8), std::span(out).subspan(8), &ops), "");
      EXPECT_EQ(ops.load(), static_cast<std::int64_t>(K * devices.size()));
      int failures_or_pull_in = 0;
      for (std::size_t l = 0; l < devices.size(); ++l) {
        ASSERT_EQ(simulate_device(job, devices[l], &alone[l]), "");
        const DeviceRecord& a = alone[l];
        const DeviceRecord& b = together[l];
        EXPECT_EQ(a.device, b.device);
        EXPECT_EQ(std::memcmp(&a.v_c_uncontrolled, &b.v_c_uncontrolled, sizeof(double)), 0);
        ASSERT_EQ(a.values.size(), b.values.size());
        EXPECT_EQ(std::memcmp(a.values.data(), b.values.data(), a.values.size() * sizeof(float)), 0)
            << id << " device " << devices[l];
        EXPECT_EQ(a.flags, b.flags) << id << " device " << devices[l];
        EXPECT_EQ(std::memcmp(a.z_last.data(), b.z_last.data(), a.z_last.size() * sizeof(float)), 0);
        for (std::uint8_t f : a.flags) failures_or_pull_in += (f & record_flag::kClosedInWindow) == 0;
      }
      // Early asks of the adaptation leave devices open at t_f: the pull-in was compared too.
      EXPECT_GT(failures_or_pull_in, 0) << id;
    }
  }
}


// `reading: identified` gives the Monte Carlo r2rd's armature reading: through the model identified from the
// held-open samples, not through the θ̂ R2R-DM chose for v_c. Read through its own θ̂, armatures the simulator
// holds closed at t_f are read open (the safe profile's latch in r2rd); through the identified model none is.
// The remaining wrong verdicts are armatures near the stop but not held (hovering, bouncing), whose tail gap is
// within a few per cent of the detector's threshold (0.1 of the stroke) either way.
TEST(DeviceSimulation, AnIdentifiedReadingIsRightWhereR2rDmsOwnThetaIsNot) {
  const StrategyPlugin p = plugin("r2r_dm");
  StrategySpec spec;
  spec.id = "r2r_dm";
  constexpr int K = 120;
  int held_read_open[2] = {0, 0}, wrong[2] = {0, 0}, unread[2] = {0, 0}, held = 0;
  for (ReadingSource reading : {ReadingSource::profile, ReadingSource::identified}) {
    Config c;
    c.mapping = Mapping::stops;
    c.reading = reading;
    const int r = reading == ReadingSource::identified;
    const DeviceJob job{&c, &p, &spec, 1, record_layout(c, spec, K)};
    for (std::uint64_t device : {0, 1, 2}) {
      DeviceRecord rec;
      ASSERT_EQ(simulate_device(job, device, &rec), "");
      for (std::uint8_t f : rec.flags) {
        const bool held_closed = (f & record_flag::kClosedInWindow) != 0;
        held += r == 0 && held_closed;
        held_read_open[r] += held_closed && (f & record_flag::kMissedClosed) != 0;
        wrong[r] += (f & (record_flag::kFalseClosed | record_flag::kMissedClosed)) != 0;
        unread[r] += (f & record_flag::kClosedUnread) != 0;
      }
    }
  }
  RecordProperty("held_read_open_profile", held_read_open[0]);
  RecordProperty("wrong_profile", wrong[0]);
  RecordProperty("wrong_identified", wrong[1]);
  RecordProperty("unread_identified", unread[1]);
  EXPECT_GT(held, 3 * K / 2);                 // R2R-DM lands: most armatures are held closed at t_f
  EXPECT_GT(held_read_open[0], 3 * K / 5);     // its own θ̂ reads many of them open
  EXPECT_EQ(held_read_open[1], 0);            // the identified model none
  EXPECT_LE(wrong[1], 3 * K / 20);            // near-stop ambiguities: at most 5 % of the operations
  EXPECT_LE(unread[1], 3 * K / 20);           // not known: at most 5 % (a noise-free sensor)
}

// A driver's drop V_d that the config does not describe. The R̂ a driver forms with its command (§5: u_hold/i_ss)
// holds the drop at the hold current only, so λ̂ is biased wherever the current is not i_ss, and the reading
// must say "not known" rather than guess. Before, a free V_d was searched with λ = λ̂ − V_d t and not applied in
// the reading: 9 of 20 unclosed armatures read closed at K on the robustness sweep's 0.5 V drop cell (gaps down
// to −11 of the stroke), the direction that hides a relay that does not close.
TEST(DeviceSimulation, UnderAnUndescribedDriverDropTheReadingIsNotKnownRatherThanWrong) {
  const StrategyPlugin p = plugin("nelder_mead");
  StrategySpec spec;
  Config c;
  c.mapping = Mapping::stops;
  c.plant.effects.driver.drop = 0.5;  // V
  constexpr int K = 60;
  const DeviceJob job{&c, &p, &spec, 1, record_layout(c, spec, K)};
  int wrong = 0, known = 0, open = 0;
  for (std::uint64_t device : {0, 2, 3}) {
    DeviceRecord rec;
    ASSERT_EQ(simulate_device(job, device, &rec), "");
    for (std::uint8_t f : rec.flags) {
      wrong += (f & (record_flag::kFalseClosed | record_flag::kMissedClosed)) != 0;
      known += (f & record_flag::kClosedUnread) == 0;
      open += (f & record_flag::kClosedInWindow) == 0;
    }
  }
  RecordProperty("wrong", wrong);
  RecordProperty("known", known);
  EXPECT_GT(open, 0);   // some armatures were not closed at t_f: "closed" could have been misread
  EXPECT_GT(known, 0);  // and some readings were made
  EXPECT_EQ(wrong, 0);
}

}  // namespace
}  // namespace r2r
