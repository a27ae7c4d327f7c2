// The measurement chain in the model (control/measurement_chain.hpp): off, the model of §3 bit for bit; on, the
// command puts the flat model's voltage on a simulated plant's coil through that plant's driver, and ŷ2 is what
// that plant's sensor reports.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/control/measurement_chain.hpp"
#include "r2r/experiment/device_record.hpp"
#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "r2r/experiment/operation_pipeline.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/driver.hpp"
#include "r2r/plant/flux_loop.hpp"
#include "r2r/plant/plant_theta.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

StrategyPlugin plugin(const char* id) {
  PluginLoad found = find_strategy(id, {R2R_TEST_PLUGIN_DIR});
  EXPECT_TRUE(found.ok()) << found.error.message;
  return *found.plugin;
}

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  for (std::size_t k = 0; k < std::min(a.size(), b.size()); ++k) m = std::max(m, std::fabs(a[k] - b[k]));
  return m;
}

// A chain written with every stage at identity is no chain: the same J, θ̂ and profiles, bit for bit, as none.
TEST(MeasurementChain, EveryStageAtIdentityIsTheModelOfSection3BitForBit) {
  const ConfigLoad absent = load_config_string("mapping: stops\n");
  const ConfigLoad identity = load_config_string(
      "mapping: stops\n"
      "model:\n"
      "  chain:\n"
      "    current_sensor: {gain: 1, offset: 0, cutoff: 0, order: 2, q: 0.5, delay: 0}\n"
      "    driver: {gain: 1, drop: 0, lag: 0}\n");
  ASSERT_TRUE(absent.ok()) << absent.message();
  ASSERT_TRUE(identity.ok()) << identity.message();
  EXPECT_FALSE(identity.config.chain.active());
  EXPECT_EQ(identity.config.chain.text(), "none");
  const StrategyPlugin p = plugin("nelder_mead");
  const Rho rho = montecarlo_device(absent.config, 1, 3);
  StrategySpec spec;
  const auto run_of = [&](const Config& c) {
    StrategyCreate made = StrategyInstance::create(p, strategy_problem(c, spec, montecarlo_strategy_seed(1, 3)));
    EXPECT_TRUE(made.ok());
    return DeviceRun(c, rho, 1, 3, std::move(*made.instance));
  };
  DeviceRun a = run_of(absent.config), b = run_of(identity.config);
  OperationRecord ra, rb;
  for (int k = 0; k < 12; ++k) {
    ASSERT_TRUE(a.step(&ra).ok());
    ASSERT_TRUE(b.step(&rb).ok());
    EXPECT_EQ(ra.metrics.J, rb.metrics.J) << k;
    EXPECT_EQ(ra.theta_used.v, rb.theta_used.v) << k;
    EXPECT_EQ(a.last_planned().profile.u, b.last_planned().profile.u) << k;
    EXPECT_EQ(a.last_planned().profile.y2_hat, b.last_planned().profile.y2_hat) << k;
    EXPECT_TRUE(b.last_planned().u_coil.empty());
  }
}

struct Played {
  Profile flat;                  // the flat model's profile of the plant's own θ
  std::vector<double> command;   // what is played
};

Played profile_for(const Rho& rho, const Timeline& tl, const SupplyLimits& supply, const MeasurementChain& chain) {
  Played p;
  p.flat.resize(tl.samples());
  EXPECT_TRUE(FlatController(tl, supply).compute(plant_theta(rho, PlantEffects{}), &p.flat).ok());
  p.command.resize(p.flat.u.size());
  EXPECT_EQ(chain.precompensate(p.flat.u, p.flat.y2_hat, p.command), 0);
  return p;
}

// Driver gain 0.95, drop 0.5 V, lag 5 µs on the simulated plant, the same in the model: the pre-compensated
// command puts on the coil (each interval's mean, as the plant's own driver stage forms it from the plant's
// current) the flat model's voltage within 1 nV (to rounding), and the armature follows the ideal driver's landing.
TEST(MeasurementChain, PrecompensatedCommandPutsTheFlatModelsVoltageOnTheCoil) {
  const Rho rho = device_rho(1, 3);
  const Timeline tl;
  const SupplyLimits supply;
  MeasurementChainOptions o;
  o.driver = {0.95, 0.5, 5e-6};
  const MeasurementChain chain(o, tl, supply);
  const Played p = profile_for(rho, tl, supply, chain);
  PullIn window_only;
  window_only.max_duration = 0.0;
  SimOptions with_driver;
  with_driver.effects.driver = {o.driver.gain, o.driver.drop, o.driver.lag};
  with_driver.supply = supply;
  SimulatedRelay ideal(rho, tl, window_only, SimOptions{}), real(rho, tl, window_only, with_driver);
  Capture ci, cr;
  ASSERT_TRUE(ideal.execute(p.flat.u, 1, &ci).ok);
  ASSERT_TRUE(real.execute(p.command, 1, &cr).ok);
  // The coil's voltage over each interval, by the plant's driver stage on the plant's own current.
  Driver stage(with_driver.effects.driver, supply);
  stage.reset();
  double worst = 0.0;
  const double dt = tl.dt();
  for (std::size_t k = 0; k < p.command.size(); ++k) {
    const AppliedVoltage a = stage.apply(p.command[k], real.trace().i[k], tl.t(static_cast<int>(k)), dt);
    worst = std::max(worst, std::fabs(interval_mean(a, tl.t(static_cast<int>(k)), dt) - p.flat.u[k]));
  }
  EXPECT_LT(worst, 1e-9) << "V";
  const double stroke = rho.z_max - rho.z_min;
  EXPECT_LT(max_abs_diff(real.trace().z, ideal.trace().z), 1e-3 * stroke);
  // The lag's output is not constant within an interval (its mean is v_k): the current at the samples differs
  // by that shape, 1e-4 of the peak current at most.
  EXPECT_LT(max_abs_diff(real.trace().i, ideal.trace().i), 1e-4) << "A";
  // Not pre-compensated, the same driver moves the landing: the test can fail.
  SimulatedRelay uncompensated(rho, tl, window_only, with_driver);
  Capture cu;
  ASSERT_TRUE(uncompensated.execute(p.flat.u, 1, &cu).ok);
  EXPECT_GT(max_abs_diff(uncompensated.trace().z, ideal.trace().z), 1e-2 * stroke);
}

// The sensor of offset 2 mA, gain 1.02, a 20 kHz filter and a one-sample delay on the simulated plant, the same
// in the model: the predicted sensed current matches the capture within 50 µA, the model's own mismatch with the
// plant's current (without the chain: mA off).
TEST(MeasurementChain, SensedPredictionMatchesTheSimulatedSensor) {
  const Rho rho = device_rho(1, 3);
  const Timeline tl;
  const SupplyLimits supply;
  MeasurementChainOptions o;
  o.current_sensor.gain = 1.02;
  o.current_sensor.offset = 2e-3;
  o.current_sensor.cutoff = 20e3;
  o.current_sensor.delay = 1;
  const MeasurementChain chain(o, tl, supply);
  Profile flat;
  flat.resize(tl.samples());
  ASSERT_TRUE(FlatController(tl, supply).compute(plant_theta(rho, PlantEffects{}), &flat).ok());
  std::vector<double> sensed = flat.y2_hat;
  chain.sense(sensed);
  SimOptions so;
  so.effects.current_sensor = {1.02, 2e-3, 20e3, 1};
  PullIn window_only;
  window_only.max_duration = 0.0;
  SimulatedRelay plant(rho, tl, window_only, so);
  Capture c;
  ASSERT_TRUE(plant.execute(flat.u, 1, &c).ok);
  const double model_error = max_abs_diff(flat.y2_hat, plant.trace().i);  // î against the plant's own current
  EXPECT_LT(max_abs_diff(sensed, c.i), 5e-5) << "A";
  EXPECT_LT(max_abs_diff(sensed, c.i), 1.1 * o.current_sensor.gain * model_error + 1e-7) << "A";
  EXPECT_GT(max_abs_diff(flat.y2_hat, c.i), 1e-3) << "A";
}

// With the eddy loop (§11.1) the coil current steps where the held voltage does, by ε Δu/(R (1 + ε)): told those
// jumps, the filter reads the plant's own current (its trace, i(t_k⁺)) as the plant's sensor does, to rounding;
// without them it smears each step over the interval before it.
TEST(MeasurementChain, ACurrentThatStepsWithTheVoltageIsReadAsThePlantsSensorReadsIt) {
  const Rho rho = device_rho(1, 3);
  const Timeline tl;
  const double epsilon = 0.05;
  MeasurementChainOptions o;
  o.current_sensor.cutoff = 20e3;
  o.current_sensor.gain = 0.98;
  o.current_sensor.delay = 1;
  const MeasurementChain chain(o, tl, SupplyLimits{});
  Profile flat;
  ASSERT_TRUE(FlatController(tl, SupplyLimits{}).compute(plant_theta(rho, PlantEffects{}), &flat).ok());
  SimOptions so;
  so.effects.current_sensor = {0.98, 0.0, 20e3, 1};
  so.effects.dynamics.eddy_epsilon = epsilon;
  PullIn window_only;
  window_only.max_duration = 0.0;
  SimulatedRelay plant(rho, tl, window_only, so);
  Capture c;
  ASSERT_TRUE(plant.execute(flat.u, 1, &c).ok);
  const std::vector<double>& u = plant.trace().u;
  std::vector<double> jumps(u.size());
  for (std::size_t k = 0; k < u.size(); ++k)
    jumps[k] = epsilon * (u[k] - (k > 0 ? u[k - 1] : 0.0)) / (rho.R * (1.0 + epsilon));
  std::vector<double> with = plant.trace().i, without = plant.trace().i;
  chain.sense(with, true, jumps);
  chain.sense(without);
  EXPECT_LT(max_abs_diff(with, c.i), 1e-12) << "A";
  EXPECT_GT(max_abs_diff(without, c.i), 1e-4) << "A";
}

// The filter against a fine integration of the same continuous filter on the same piecewise-linear current, the
// second order (Butterworth and two coincident poles) as the first; a fractional delay of a ramp is exact.
TEST(MeasurementChain, FilterAndFractionalDelayAreExactForAPiecewiseLinearCurrent) {
  const Timeline tl;
  const double h = tl.dt();
  std::vector<double> x(120);
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = 0.3 * std::sin(0.21 * static_cast<double>(k)) + 0.002 * k;
  for (int order : {1, 2}) {
    for (double q : {0.7071067811865476, 0.5}) {
      MeasurementChainOptions o;
      o.current_sensor.cutoff = 20e3;
      o.current_sensor.order = order;
      o.current_sensor.q = q;
      std::vector<double> y = x;
      MeasurementChain(o, tl, SupplyLimits{}).sense(y);
      // RK4 with 2000 steps a period on the line between the samples, at rest with no current before t_0.
      const double w = 2.0 * M_PI * o.current_sensor.cutoff;
      double s[2] = {0.0, 0.0};
      const auto f = [&](const double* st, double u, double* d) {
        if (order == 1) {
          d[0] = w * (u - st[0]), d[1] = 0.0;
        } else {
          d[0] = st[1], d[1] = w * w * (u - st[0]) - w / q * st[1];
        }
      };
      double worst = std::fabs(y[0]);
      for (std::size_t k = 1; k < x.size(); ++k) {
        const int m = 2000;
        const double dt = h / m;
        for (int j = 0; j < m; ++j) {
          const auto u_at = [&](double t) { return x[k - 1] + (x[k] - x[k - 1]) * t / h; };
          const double t = j * dt;
          double k1[2], k2[2], k3[2], k4[2], tmp[2];
          f(s, u_at(t), k1);
          for (int r = 0; r < 2; ++r) tmp[r] = s[r] + 0.5 * dt * k1[r];
          f(tmp, u_at(t + 0.5 * dt), k2);
          for (int r = 0; r < 2; ++r) tmp[r] = s[r] + 0.5 * dt * k2[r];
          f(tmp, u_at(t + 0.5 * dt), k3);
          for (int r = 0; r < 2; ++r) tmp[r] = s[r] + dt * k3[r];
          f(tmp, u_at(t + dt), k4);
          for (int r = 0; r < 2; ++r) s[r] += dt / 6.0 * (k1[r] + 2 * k2[r] + 2 * k3[r] + k4[r]);
        }
        worst = std::max(worst, std::fabs(y[k] - s[0]));
      }
      EXPECT_LT(worst, 1e-9) << "order " << order << " q " << q;
    }
  }
  MeasurementChainOptions o;
  o.current_sensor.delay = 2.25;
  std::vector<double> ramp(40);
  for (std::size_t k = 0; k < ramp.size(); ++k) ramp[k] = 1e-3 * static_cast<double>(k);
  MeasurementChain(o, tl, SupplyLimits{}).sense(ramp);
  for (std::size_t k = 3; k < ramp.size(); ++k) EXPECT_NEAR(ramp[k], 1e-3 * (static_cast<double>(k) - 2.25), 1e-15);
  EXPECT_EQ(ramp[0], 0.0);  // before t_0: the reading of no current
  EXPECT_EQ(ramp[1], 0.0);
}

// From the current alone a sensor gain g is the scale of θ3, θ4, θ5, θ8, θ9 (and R̂ = θ7, measured through the
// same sensor, is R/g): the two models play the same profile and predict the same sensed current.
TEST(MeasurementChain, SensorGainIsConfoundedWithTheScaleOfTheMagneticParameters) {
  const Rho rho = device_rho(1, 3);
  const Timeline tl;
  const double g = 1.03;
  const Theta theta = theta_of(rho);
  Theta scaled = theta;
  for (int j : {3, 4, 5, 8, 9}) scaled(j) *= g;
  scaled(7) /= g;
  Profile a, b;
  a.resize(tl.samples()), b.resize(tl.samples());
  const FlatController fc(tl, SupplyLimits{});
  ASSERT_TRUE(fc.compute(theta, &a).ok());
  ASSERT_TRUE(fc.compute(scaled, &b).ok());
  MeasurementChainOptions o;
  o.current_sensor.gain = g;
  MeasurementChain(o, tl, SupplyLimits{}).sense(a.y2_hat);
  const double i_max = *std::max_element(b.y2_hat.begin(), b.y2_hat.end());
  const double u_max = *std::max_element(b.u.begin(), b.u.end());
  EXPECT_LT(max_abs_diff(a.y2_hat, b.y2_hat), 1e-9 * i_max);
  EXPECT_LT(max_abs_diff(a.u, b.u), 1e-9 * u_max);
}

// The sensor's offset from the samples before any current flowed, through the pipeline of r2r-sim: a plant of
// offset 2 mA with 1 mA of noise and a 12-bit ADC, and the same with an eddy loop and a one-sample delay (whose
// first two samples read no current): within 4σ of 2 mA after 40 operations, σ that of 40 noisy samples; a
// configured offset of 0 contradicts it, the plant's does not.
TEST(MeasurementChain, SensorOffsetIsIdentifiedFromTheSamplesBeforeAnyCurrent) {
  const StrategyPlugin p = plugin("nelder_mead");
  const char* plants[] = {
      "plant: {sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 12}, effects: {current_sensor: {offset: 2.0e-3}}}\n",
      "plant: {sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 12},\n"
      "        effects: {eddy: {epsilon: 0.03}, current_sensor: {offset: 2.0e-3, delay: 1}}}\n"};
  for (const char* plant : plants) {
    for (const char* model : {"", "model: {chain: {current_sensor: {offset: 2.0e-3}}}\n"}) {
      const ConfigLoad l = load_config_string(std::string("mapping: stops\n") + plant + model);
      ASSERT_TRUE(l.ok()) << l.message();
      const Config& c = l.config;
      const Rho rho = montecarlo_device(c, 1, 3);
      StrategySpec spec;
      StrategyCreate made = StrategyInstance::create(p, strategy_problem(c, spec, montecarlo_strategy_seed(1, 3)));
      ASSERT_TRUE(made.ok());
      DeviceRun run(c, rho, 1, 3, std::move(*made.instance));
      OperationRecord r;
      constexpr int K = 40;
      for (int k = 0; k < K; ++k) ASSERT_TRUE(run.step(&r).ok());
      const OperationOutcome& out = run.last_outcome();
      const double sigma = out.sensor_offset_uncertainty;
      EXPECT_NEAR(out.sensor_offset, 2e-3, 4.0 * sigma) << plant << model;
      EXPECT_GT(sigma, 0.5e-3 / std::sqrt(K)) << plant;
      EXPECT_LT(sigma, 2.0e-3 / std::sqrt(K)) << plant;
      EXPECT_EQ(out.chain_contradiction.empty(), *model != '\0') << plant << model << out.chain_contradiction;
    }
  }
}

// An offset nobody configured: the reading model, which models the coil, removes the identified one once the
// captures contradict the configured 0. Before, the offset's 2 mA scaled λ̂ and the reading model took θ5 2.5×,
// θ6 1.3×, θ8 0.73 of the device's (docs/results/identification.md); now within 0.1 %, with the contradiction
// still reported, and the R̂ the next operation is planned with untouched (the configured chain's).
TEST(MeasurementChain, TheReadingModelRemovesAnIdentifiedOffsetTheConfigContradicts) {
  const StrategyPlugin p = plugin("nelder_mead");
  const ConfigLoad l = load_config_string("mapping: stops\nplant: {effects: {current_sensor: {offset: 2.0e-3}}}\n");
  ASSERT_TRUE(l.ok()) << l.message();
  for (std::uint64_t device : {3u, 4u, 5u}) {
    const Rho rho = montecarlo_device(l.config, 1, device);
    StrategySpec spec;
    StrategyCreate made =
        StrategyInstance::create(p, strategy_problem(l.config, spec, montecarlo_strategy_seed(1, device)));
    ASSERT_TRUE(made.ok());
    DeviceRun run(l.config, rho, 1, device, std::move(*made.instance));
    OperationRecord r;
    for (int k = 0; k < 12; ++k) ASSERT_TRUE(run.step(&r).ok());
    EXPECT_FALSE(run.last_outcome().chain_contradiction.empty());
    const Theta truth = plant_theta(rho, l.config.plant.effects);
    const ReadingModel& m = run.pipeline().reading_model();
    ASSERT_TRUE(m.trusted());
    for (int j : {5, 6, 8}) EXPECT_NEAR(m.theta()(j) / truth(j), 1.0, 1e-3) << "theta" << j << " device " << device;
    // Planned with the driver's R̂ as the configured chain (none) reads it: the offset's −0.8 % stays there.
    EXPECT_NEAR(run.R_hat() / rho.R, 0.992, 0.003);
  }
}

// The R̂ a driver forms from its command and its sensor's reading is not the coil's under a chain: with the chain
// in the model, the R̂ the next operation uses (θ7) is the coil's resistance; without it, off by the sensor's gain
// and offset and the driver's drop.
TEST(MeasurementChain, TheNextOperationsRHatIsTheCoilsThroughTheChain) {
  const StrategyPlugin p = plugin("nelder_mead");
  const std::string plant =
      "mapping: stops\nplant: {effects: {current_sensor: {gain: 1.02, offset: 2.0e-3}, driver: {drop: 0.5}}}\n";
  for (const bool chained : {false, true}) {
    const ConfigLoad l = load_config_string(
        plant + (chained ? "model: {chain: {current_sensor: {gain: 1.02, offset: 2.0e-3}, driver: {drop: 0.5}}}\n" : ""));
    ASSERT_TRUE(l.ok()) << l.message();
    const Rho rho = montecarlo_device(l.config, 1, 3);
    StrategySpec spec;
    StrategyCreate made =
        StrategyInstance::create(p, strategy_problem(l.config, spec, montecarlo_strategy_seed(1, 3)));
    ASSERT_TRUE(made.ok());
    DeviceRun run(l.config, rho, 1, 3, std::move(*made.instance));
    OperationRecord r;
    ASSERT_TRUE(run.step(&r).ok());
    const double off = run.last_outcome().R_hat / rho.R - 1.0;
    if (chained)
      EXPECT_LT(std::fabs(off), 1e-9) << off;
    else
      EXPECT_GT(std::fabs(off), 0.01) << off;  // −1.4 %
  }
}

// The closed detector models the coil: with a chain in the model it is given the coil's voltage, the current
// through the sensor's inverse and the coil's R̂. On a plant with a 0.5 V drop, a 2 mA offset and a sensor gain
// of 1.02, with that chain configured, it misreads the armature no more often than on the plant of §2 without
// a chain (before: every armature held closed was read open, the sweep's drop_chain cell).
TEST(MeasurementChain, TheClosedDetectorReadsTheCoilThroughTheChain) {
  const StrategyPlugin p = plugin("nelder_mead");
  const auto misreads = [&](const std::string& yaml, int* closed) {
    const ConfigLoad l = load_config_string("mapping: stops\n" + yaml);
    EXPECT_TRUE(l.ok()) << l.message();
    const Rho rho = montecarlo_device(l.config, 1, 3);
    StrategySpec spec;
    StrategyCreate made =
        StrategyInstance::create(p, strategy_problem(l.config, spec, montecarlo_strategy_seed(1, 3)));
    EXPECT_TRUE(made.ok());
    DeviceRun run(l.config, rho, 1, 3, std::move(*made.instance));
    OperationRecord r;
    int wrong = 0;
    *closed = 0;
    for (int k = 0; k < 30; ++k) {
      EXPECT_TRUE(run.step(&r).ok());
      const OperationOutcome& out = run.last_outcome();
      *closed += out.truth_closed ? 1 : 0;
      wrong += (out.flags & (record_flag::kMissedClosed | record_flag::kFalseClosed)) != 0 ? 1 : 0;
    }
    return wrong;
  };
  int closed_plain = 0, closed_chain = 0;
  const int plain = misreads("", &closed_plain);
  const int chained = misreads(
      "plant: {effects: {current_sensor: {gain: 1.02, offset: 2.0e-3}, driver: {drop: 0.5}}}\n"
      "model: {chain: {current_sensor: {gain: 1.02, offset: 2.0e-3}, driver: {drop: 0.5}}}\n",
      &closed_chain);
  EXPECT_GT(closed_chain, 0);
  EXPECT_LE(chained, plain) << "plain " << plain << " of " << closed_plain << " closed, chained " << chained
                                << " of " << closed_chain;
}

TEST(MeasurementChain, BadValuesNameTheFileLineKeyValueAndRange) {
  const struct {
    const char* yaml;
    const char* key;
    const char* says;
  } cases[] = {
      {"model:\n  chain:\n    current_sensor: {cutoff: -5}\n", "model.chain.current_sensor.cutoff",
       "must be in [0, 1e7] Hz, got -5"},
      {"model:\n  chain:\n    current_sensor: {order: 3}\n", "model.chain.current_sensor.order", "must be 1 or 2, got 3"},
      {"model:\n  chain:\n    current_sensor: {delay: 900}\n", "model.chain.current_sensor.delay",
       "must be in [0, 100] samples, got 900"},
      {"model:\n  chain:\n    current_sensor: {delay: 0.5}\n", "", ""},
      {"model:\n  chain:\n    current_sensor: {delay: 90}\ntimeline: {f_s: 10000}\n", "model.chain.current_sensor.delay",
       "90 samples must be shorter than the window of 80 samples"},
      {"model:\n  chain:\n    current_sensor: {offset: 0.5}\n", "model.chain.current_sensor.offset",
       "must be in [-0.1, 0.1] A, got 0.5"},
      {"model:\n  chain:\n    driver: {drop: -1}\n", "model.chain.driver.drop", "must be in [0, 5] V, got -1"},
      {"model:\n  chain:\n    driver: {lag: .nan}\n", "model.chain.driver.lag", "nan"},
      {"model:\n  chain:\n    driver: {gian: 1}\n", "model.chain.driver.gian", "unknown key"},
  };
  for (const auto& c : cases) {
    const ConfigLoad l = load_config_string(c.yaml, "chain.yaml");
    if (*c.key == '\0') {
      EXPECT_TRUE(l.ok()) << l.message();
      continue;
    }
    ASSERT_FALSE(l.ok()) << c.yaml;
    const auto it = std::find_if(l.errors.begin(), l.errors.end(), [&](const ConfigError& e) { return e.key == c.key; });
    ASSERT_NE(it, l.errors.end()) << l.message();
    const ConfigError& e = *it;
    EXPECT_EQ(e.file, "chain.yaml");
    EXPECT_EQ(e.line, 3) << e.str();
    EXPECT_EQ(e.key, c.key) << e.str();
    EXPECT_NE(e.message.find(c.says), std::string::npos) << e.str();
  }
}

}  // namespace
}  // namespace r2r
