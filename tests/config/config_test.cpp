// The config loader: the shipped files, every kind of error with its position, devices, strategies, extension
// sections, robustness, and docs/config.md against the loader's keys and defaults.hpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/config/config.hpp"
#include "r2r/config/yaml_reader.hpp"
#include "r2r/defaults.hpp"
#include "r2r/model/device.hpp"

namespace r2r {
namespace {

const std::string kSource = R2R_SOURCE_DIR;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void expect_same_rho(const Rho& a, const Rho& b) {
  EXPECT_EQ(a.vector(), b.vector());
  EXPECT_EQ(a.z_min, b.z_min);
  EXPECT_EQ(a.z_max, b.z_max);
}

void expect_same_strategy(const StrategySpec& a, const StrategySpec& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.options_yaml, b.options_yaml);
  EXPECT_EQ(a.adapted, b.adapted);
  EXPECT_EQ(a.bound_lower, b.bound_lower);
  EXPECT_EQ(a.bound_upper, b.bound_upper);
  EXPECT_EQ(a.initial_step, b.initial_step);
}

// Field by field: the config structs have no operator==, and comparing them here says what "equal" means.
void expect_same(const Config& a, const Config& b) {
  EXPECT_EQ(a.device.kind, b.device.kind);
  expect_same_rho(a.device.resolve(), b.device.resolve());
  EXPECT_EQ(a.timeline.t_p, b.timeline.t_p);
  EXPECT_EQ(a.timeline.T, b.timeline.T);
  EXPECT_EQ(a.timeline.t_f, b.timeline.t_f);
  EXPECT_EQ(a.timeline.f_s, b.timeline.f_s);
  EXPECT_EQ(a.timeline.margin, b.timeline.margin);
  EXPECT_EQ(a.timeline.margin_ramp, b.timeline.margin_ramp);
  EXPECT_EQ(a.mapping, b.mapping);
  EXPECT_EQ(a.supply.u_min, b.supply.u_min);
  EXPECT_EQ(a.supply.u_max, b.supply.u_max);
  EXPECT_EQ(a.pull_in.rated_voltage, b.pull_in.rated_voltage);
  EXPECT_EQ(a.pull_in.max_duration, b.pull_in.max_duration);
  EXPECT_EQ(a.pull_in.driver_pulse, b.pull_in.driver_pulse);
  EXPECT_EQ(a.plant.integrator, b.plant.integrator);
  EXPECT_EQ(a.plant.substeps, b.plant.substeps);
  EXPECT_EQ(a.plant.rtol, b.plant.rtol);
  EXPECT_EQ(a.plant.contact.restitution, b.plant.contact.restitution);
  EXPECT_EQ(a.plant.contact.sticking_speed, b.plant.contact.sticking_speed);
  EXPECT_EQ(a.plant.contact.resolution, b.plant.contact.resolution);
  EXPECT_EQ(a.plant.contact.near_gap, b.plant.contact.near_gap);
  EXPECT_EQ(a.plant.sensor.current_sigma, b.plant.sensor.current_sigma);
  EXPECT_EQ(a.plant.sensor.adc, b.plant.sensor.adc);
  EXPECT_EQ(a.plant.sensor.adc_bits, b.plant.sensor.adc_bits);
  EXPECT_EQ(a.plant.sensor.adc_range, b.plant.sensor.adc_range);
  EXPECT_EQ(a.plant.sensor.resistance_sigma, b.plant.sensor.resistance_sigma);
  EXPECT_EQ(a.plant.sensor.impact_sensor, b.plant.sensor.impact_sensor);
  EXPECT_EQ(a.plant.noise_seed, b.plant.noise_seed);
  EXPECT_EQ(a.plant.device_index, b.plant.device_index);
  expect_same_strategy(a.strategy, b.strategy);
  ASSERT_EQ(a.strategies.size(), b.strategies.size());
  for (std::size_t i = 0; i < a.strategies.size(); ++i) expect_same_strategy(a.strategies[i], b.strategies[i]);
  EXPECT_EQ(a.sections, b.sections);
}

// Structural equality of two YAML trees (yaml-cpp's == compares identity).
bool same_yaml(const YAML::Node& a, const YAML::Node& b) {
  if (a.Type() != b.Type()) return false;
  if (a.IsScalar()) return a.Scalar() == b.Scalar();
  if (a.size() != b.size()) return false;
  if (a.IsSequence()) {
    for (std::size_t i = 0; i < a.size(); ++i)
      if (!same_yaml(a[i], b[i])) return false;
    return true;
  }
  if (a.IsMap()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      const YAML::Node other = b[it->first.Scalar()];
      if (!other || !same_yaml(it->second, other)) return false;
    }
  }
  return true;
}

std::string all(const ConfigLoad& l) { return l.message(); }

// --- the shipped files -------------------------------------------------------------------------------------

TEST(ConfigFiles, NominalYamlIsTheDefaults) {
  const ConfigLoad l = load_config_file(kSource + "/configs/nominal.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  Config defaults;
  defaults.source = l.config.source;
  expect_same(l.config, defaults);
  EXPECT_EQ(l.config.device.kind, DeviceSpec::Kind::nominal);
  EXPECT_EQ(l.config.source, kSource + "/configs/nominal.yaml");
  // Every key of the file was seen: the file documents every default.
  EXPECT_GT(l.config.position("timeline.margin_ramp").line, 0);
  EXPECT_GT(l.config.position("plant.sensor.impact_sensor").line, 0);
}

TEST(ConfigFiles, StopsYamlIsSeededDeviceThreeUnderStops) {
  const ConfigLoad l = load_config_file(kSource + "/configs/stops.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  EXPECT_EQ(l.config.mapping, Mapping::stops);
  EXPECT_EQ(l.config.device.kind, DeviceSpec::Kind::seeded);
  EXPECT_EQ(l.config.device.seed, 1u);
  EXPECT_EQ(l.config.device.index, 3u);
  expect_same_rho(l.config.device.resolve(), device_rho(1, 3));
  EXPECT_EQ(l.config.plant.noise_seed, 1u);  // defaulted from the device
  EXPECT_EQ(l.config.plant.device_index, 3u);
  EXPECT_TRUE(l.config.strategy.adapted.empty());  // the mapping's default
}

TEST(ConfigFiles, EveryShippedConfigLoads) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(kSource + "/configs")) {
    if (e.path().extension() != ".yaml") continue;
    const ConfigLoad l = load_config_file(e.path().string());
    EXPECT_TRUE(l.ok()) << l.message();
    ++n;
  }
  EXPECT_GE(n, 12);
  const ConfigLoad x = load_config_file(kSource + "/configs/extended-stops.yaml");
  ASSERT_TRUE(x.ok());
  EXPECT_TRUE(x.config.model.eddy);
  ASSERT_EQ(x.config.strategies.size(), 2u);
  EXPECT_TRUE(x.config.strategies[0].adapted.empty());  // the default: θ1..θ6, θ8, θ9, θ10
  EXPECT_EQ(x.config.strategies[1].adapted, (std::vector<int>{1, 2, 3, 4, 5, 6, 8, 9}));
}

TEST(ConfigFiles, EmptyTextIsTheDefaults) {
  const ConfigLoad l = load_config_string("# nothing but a comment\n", "empty.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  Config defaults;
  defaults.source = "empty.yaml";
  expect_same(l.config, defaults);
}

// --- every key is read -------------------------------------------------------------------------------------

const char* const kEveryKey = R"(device:
  rho: {m: 1.7e-3, k_s: 56, z_s: 0.018, c: 3.0e-5, k_g: 7700, R_g0: 3.9, R_c0: 1.4, lambda_sat: 0.023, R: 51}
  z_min: 1.0e-5
  z_max: 0.9e-3
timeline: {t_p: 1.5e-3, T: 5.0e-3, t_f: 9.0e-3, f_s: 200000, margin: 0.3, margin_ramp: 0.4e-3}
mapping: stops
model:
  eddy: true
  theta10_nominal: 5.0e-4
  theta10_scale: 2.0e-3
  theta10_bounds: [0, 3]
  theta10_step: 0.5
  chain:
    current_sensor: {gain: 1.01, offset: 2.0e-3, cutoff: 50000, order: 2, q: 0.5, delay: 1.5}
    driver: {gain: 0.98, drop: 0.3, lag: 5.0e-6}
adequacy: {factor: 5, window: 30, warmup: 40, sigma: 1.0e-3, numerical_floor: 2.0e-12, converging_factor: 3,
           sigma_min: 1.0e-4, sigma_max: 0.05, sigma_jump: 3, consistency: true, consistency_tolerance: 0.05,
           consistency_theta10: 2.0e-3}
supply: {u_min: -24, u_max: 36}
pull_in: {rated_voltage: 24, max_duration: 15.0e-3, driver_pulse: 5.0e-3}
actuation: flux
reading: identified
plant:
  integrator: cvode
  substeps: 4
  rtol: 1.0e-8
  contact: {restitution: 0.3, sticking_speed: 2.0e-3, resolution: 2.0e-6, near_gap: 20.0e-6}
  sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 14, adc_range: 2.0, resistance_sigma: 0.1, impact_sensor: false}
  noise_seed: 77
  flux_loop: {kp: 1.0e4, ki: 2.0e6}
  effects:
    preset: none
    eddy: {epsilon: 0.01}
    gap: {kappa: 0.05}
    drift: {alpha_cu: 4.0e-3, temperature: [[1, 0], [10, 20]], steps: [{operation: 5, parameter: k_s, relative: -0.02}]}
    driver: {gain: 0.98, drop: 0.2, lag: 2.0e-6}
    current_sensor: {gain: 1.02, offset: 1.0e-3, cutoff: 50000, delay: 1}
    impact_sensor: {sigma_r: 0, sigma_f: 0}
strategy: {id: ceres, adapted: [1, 2, 8], bounds: [0.25, 4], initial_step: 0.1, options: {max_iter: 5}}
strategies:
  - {id: nelder_mead}
daemon: {socket: /run/r2r.sock}
montecarlo: {devices: 10}
run: {operations: 3}
experiment: {name: x}
robustness: {devices: 2}
)";

TEST(ConfigKeys, EveryKeyIsReadIntoItsField) {
  const ConfigLoad l = load_config_string(kEveryKey, "every.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  const Config& c = l.config;
  // Each value differs from its default, so a key that is accepted but not read fails here.
  Rho r = c.device.resolve();
  EXPECT_EQ(c.device.kind, DeviceSpec::Kind::rho);
  EXPECT_EQ(r.vector(), (std::array<double, 9>{1.7e-3, 56, 0.018, 3.0e-5, 7700, 3.9, 1.4, 0.023, 51}));
  EXPECT_EQ(r.z_min, 1.0e-5);
  EXPECT_EQ(r.z_max, 0.9e-3);
  EXPECT_EQ(c.timeline.t_p, 1.5e-3);
  EXPECT_EQ(c.timeline.T, 5.0e-3);
  EXPECT_EQ(c.timeline.t_f, 9.0e-3);
  EXPECT_EQ(c.timeline.f_s, 200000);
  EXPECT_EQ(c.timeline.margin, 0.3);
  EXPECT_EQ(c.timeline.margin_ramp, 0.4e-3);
  EXPECT_EQ(c.mapping, Mapping::stops);
  EXPECT_TRUE(c.model.eddy);
  EXPECT_EQ(c.model.theta10_nominal, 5.0e-4);
  EXPECT_EQ(c.model.theta10_scale, 2.0e-3);
  EXPECT_EQ(c.model.theta10_lower, 0.0);
  EXPECT_EQ(c.model.theta10_upper, 3.0);
  EXPECT_EQ(c.model.theta10_step, 0.5);
  EXPECT_EQ(c.chain.current_sensor.order, 2);
  EXPECT_EQ(c.chain.current_sensor.delay, 1.5);
  EXPECT_EQ(c.chain.driver.lag, 5.0e-6);
  EXPECT_EQ(c.adequacy.factor, 5);
  EXPECT_EQ(c.adequacy.window, 30);
  EXPECT_EQ(c.adequacy.warmup, 40);
  EXPECT_EQ(c.adequacy.sigma, 1.0e-3);
  EXPECT_EQ(c.adequacy.numerical_floor, 2.0e-12);
  EXPECT_EQ(c.adequacy.converging_factor, 3.0);
  EXPECT_EQ(c.adequacy.sigma_min, 1.0e-4);
  EXPECT_EQ(c.adequacy.sigma_max, 0.05);
  EXPECT_EQ(c.adequacy.sigma_jump, 3);
  EXPECT_TRUE(c.adequacy.consistency);
  EXPECT_EQ(c.adequacy.consistency_tolerance, 0.05);
  EXPECT_EQ(c.adequacy.consistency_theta10, 2.0e-3);
  EXPECT_EQ(c.supply.u_min, -24);
  EXPECT_EQ(c.supply.u_max, 36);
  EXPECT_EQ(c.pull_in.rated_voltage, 24);
  EXPECT_EQ(c.pull_in.max_duration, 15.0e-3);
  EXPECT_EQ(c.pull_in.driver_pulse, 5.0e-3);
  EXPECT_EQ(c.plant.integrator, Integrator::cvode);
  EXPECT_EQ(c.plant.substeps, 4);
  EXPECT_EQ(c.plant.rtol, 1.0e-8);
  EXPECT_EQ(c.plant.contact.restitution, 0.3);
  EXPECT_EQ(c.plant.contact.sticking_speed, 2.0e-3);
  EXPECT_EQ(c.plant.contact.resolution, 2.0e-6);
  EXPECT_EQ(c.plant.contact.near_gap, 20.0e-6);
  EXPECT_EQ(c.plant.sensor.current_sigma, 1.0e-3);
  EXPECT_TRUE(c.plant.sensor.adc);
  EXPECT_EQ(c.plant.sensor.adc_bits, 14);
  EXPECT_EQ(c.plant.sensor.adc_range, 2.0);
  EXPECT_EQ(c.plant.sensor.resistance_sigma, 0.1);
  EXPECT_FALSE(c.plant.sensor.impact_sensor);
  EXPECT_EQ(c.plant.noise_seed, 77u);
  EXPECT_EQ(c.actuation, Actuation::flux);
  EXPECT_EQ(c.reading, ReadingSource::identified);
  EXPECT_EQ(c.plant.flux_loop.kp, 1.0e4);
  EXPECT_EQ(c.plant.flux_loop.ki, 2.0e6);
  EXPECT_EQ(c.strategy.id, "ceres");
  EXPECT_EQ(c.strategy.adapted, (std::vector<int>{1, 2, 8}));
  EXPECT_EQ(c.strategy.bound_lower, 0.25);
  EXPECT_EQ(c.strategy.bound_upper, 4);
  EXPECT_EQ(c.strategy.initial_step, 0.1);
  EXPECT_EQ(c.strategy.options_yaml, "{max_iter: 5}\n");  // flow style kept
  ASSERT_EQ(c.strategies.size(), 1u);
  EXPECT_EQ(c.sections.size(), extension_sections().size());

  // And this text uses every key of the schema except the two device kinds it cannot combine with `rho`.
  for (const auto& key : config_keys()) {
    if (key == "device.nominal" || key == "device.seed" || key == "device.index") continue;
    EXPECT_EQ(c.positions.count(key), 1u) << key;
  }
}

// --- errors, table-driven ----------------------------------------------------------------------------------

struct BadCase {
  std::string yaml;
  int line;             // 1-based line the error must point at
  std::string key;      // dotted key it must name
  std::string message;  // substring of its message
};

std::ostream& operator<<(std::ostream& os, const BadCase& c) { return os << c.key << " @" << c.line; }

class ConfigErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(ConfigErrors, NameFileLineAndKey) {
  const BadCase& c = GetParam();
  const ConfigLoad l = load_config_string(c.yaml, "case.yaml");
  ASSERT_FALSE(l.ok()) << c.yaml;
  const auto it = std::find_if(l.errors.begin(), l.errors.end(), [&](const ConfigError& e) {
    return e.key == c.key && e.message.find(c.message) != std::string::npos;
  });
  ASSERT_NE(it, l.errors.end()) << "no error for " << c.key << " with '" << c.message << "' in:\n" << all(l);
  EXPECT_EQ(it->file, "case.yaml");
  EXPECT_EQ(it->line, c.line) << it->str();
  EXPECT_GT(it->column, 0) << it->str();
  EXPECT_EQ(it->str().rfind("case.yaml:" + std::to_string(c.line) + ":", 0), 0u) << it->str();
}

const std::string kTimeline = "mapping: paper\ntimeline:\n";  // timeline keys start on line 3

INSTANTIATE_TEST_SUITE_P(
    Timeline, ConfigErrors,
    ::testing::Values(
        BadCase{kTimeline + "  t_p: -1\n", 3, "timeline.t_p", "must be > 0 s, got -1"},
        BadCase{kTimeline + "  T: 0\n", 3, "timeline.T", "must be > 0 s, got 0"},
        BadCase{kTimeline + "  t_p: 2e-3\n  T: 4.5e-3\n  t_f: 5e-3\n", 5, "timeline.t_f",
                "t_p + T = 6.5e-3 s must not exceed t_f = 5e-3 s"},
        // Only T was written: the window problem points at T's line.
        BadCase{kTimeline + "  margin: 0.1\n  T: 7e-3\n", 4, "timeline.t_f", "must not exceed t_f = 8e-3 s"},
        BadCase{kTimeline + "  f_s: fast\n", 3, "timeline.f_s", "expected a number, got 'fast'"},
        BadCase{kTimeline + "  t_f: 8.005e-3\n", 3, "timeline.t_f", "whole number of samples"},
        BadCase{kTimeline + "  margin: -0.1\n", 3, "timeline.margin", "must be >= 0, got -0.1"},
        BadCase{kTimeline + "  margin_ramp: 3e-3\n", 3, "timeline.margin_ramp", "must not exceed t_f"},
        BadCase{kTimeline + "  t_p: .nan\n", 3, "timeline.t_p", "must be a finite number, got '.nan'"},
        BadCase{kTimeline + "  T: .inf\n", 3, "timeline.T", "must be a finite number, got '.inf'"},
        BadCase{kTimeline + "  t_p: \"2e-3\"\n", 3, "timeline.t_p", "quoted string"},
        BadCase{kTimeline + "  t_p:\n  T: 4e-3\n", 3, "timeline.t_p", "expected a value, got null"},
        BadCase{kTimeline + "  tp: 1e-3\n", 3, "timeline.tp", "did you mean 't_p'?"},
        BadCase{kTimeline + "  t_p: 1e-3\n  t_p: 2e-3\n", 4, "timeline.t_p", "duplicate key (first at line 3)"},
        BadCase{"timeline: 5\n", 1, "timeline", "expected a mapping"}));

INSTANTIATE_TEST_SUITE_P(
    Limits, ConfigErrors,
    ::testing::Values(
        BadCase{"supply:\n  u_min: -10\n  u_max: -20\n", 3, "supply.u_max", "must be > 0 V"},
        BadCase{"supply:\n  u_min: 5\n", 2, "supply.u_min", "must be <= 0 V"},
        BadCase{"supply: {u_max: x}\n", 1, "supply.u_max", "expected a number, got 'x'"},
        BadCase{"pull_in:\n  rated_voltage: 0\n", 2, "pull_in.rated_voltage", "must be > 0 V, got 0"},
        BadCase{"mapping: stops\nreading: strategy\n", 2, "reading",
                "expected one of profile, identified, got 'strategy'"},
        BadCase{"pull_in:\n  max_duration: -1\n", 2, "pull_in.max_duration", "must be > 0 s"},
        BadCase{"pull_in:\n  driver_pulse: .inf\n", 2, "pull_in.driver_pulse", "finite"},
        BadCase{"supply:\n  u_max: 24\npull_in:\n  rated_voltage: 30\n", 4, "pull_in.rated_voltage",
                "30 V exceeds supply.u_max = 24 V"},
        // The rated voltage was left at its default: point at the supply limit that was written.
        BadCase{"supply:\n  u_max: 24\n", 2, "pull_in.rated_voltage", "exceeds"}));

INSTANTIATE_TEST_SUITE_P(
    Plant, ConfigErrors,
    ::testing::Values(
        BadCase{"plant:\n  integrator: rk4\n", 2, "plant.integrator", "expected one of fast, cvode, got 'rk4'"},
        BadCase{"plant:\n  substeps: 0\n", 2, "plant.substeps", "must be in 1..1000, got 0"},
        BadCase{"plant:\n  substeps: 1001\n", 2, "plant.substeps", "must be in 1..1000"},
        BadCase{"plant:\n  substeps: 2.5\n", 2, "plant.substeps", "expected an integer, got '2.5'"},
        BadCase{"plant:\n  rtol: 1e-2\n", 2, "plant.rtol", "must be in (0, 1e-3]"},
        BadCase{"plant:\n  rtol: 0\n", 2, "plant.rtol", "must be in (0, 1e-3]"},
        BadCase{"plant:\n  contact:\n    restitution: 1\n", 3, "plant.contact.restitution", "[0, 1)"},
        BadCase{"plant:\n  contact:\n    sticking_speed: 0\n", 3, "plant.contact.sticking_speed", "> 0 m/s"},
        BadCase{"plant:\n  contact:\n    resolution: -1e-6\n", 3, "plant.contact.resolution", "> 0 m"},
        BadCase{"plant:\n  contact:\n    near_gap: 0\n", 3, "plant.contact.near_gap", "> 0 m"},
        BadCase{"plant:\n  contact:\n    restitutoin: 0\n", 3, "plant.contact.restitutoin", "'restitution'"},
        BadCase{"plant:\n  sensor:\n    adc_bits: 0\n", 3, "plant.sensor.adc_bits", "1..24"},
        BadCase{"plant:\n  sensor:\n    adc_bits: 25\n", 3, "plant.sensor.adc_bits", "1..24, got 25"},
        BadCase{"plant:\n  sensor:\n    adc_range: 0\n", 3, "plant.sensor.adc_range", "> 0 A"},
        BadCase{"plant:\n  sensor:\n    current_sigma: -1\n", 3, "plant.sensor.current_sigma", ">= 0 A"},
        BadCase{"plant:\n  sensor:\n    resistance_sigma: -0.1\n", 3, "plant.sensor.resistance_sigma", ">= 0"},
        BadCase{"plant:\n  sensor:\n    adc: yes\n", 3, "plant.sensor.adc", "expected true or false"},
        BadCase{"plant:\n  noise_seed: -1\n", 2, "plant.noise_seed", "expected a non-negative integer"}));

INSTANTIATE_TEST_SUITE_P(
    Device, ConfigErrors,
    ::testing::Values(
        BadCase{"device:\n  rho:\n    m: -1\n", 3, "device.rho.m", "must be > 0 kg, got -1"},
        BadCase{"device:\n  rho:\n    c: -1e-5\n", 3, "device.rho.c", ">= 0"},
        BadCase{"device:\n  rho:\n    mass: 1\n", 3, "device.rho.mass", "unknown key"},
        BadCase{"device:\n  z_max: 0.02\n", 2, "device.rho.z_s", "the spring must hold the armature open"},
        BadCase{"device:\n  z_min: -1e-3\n", 2, "device.z_min", ">= 0 m"},
        BadCase{"device:\n  z_min: 2e-3\n  z_max: 1e-3\n", 3, "device.z_max", "must be > z_min"},
        BadCase{"device:\n  nominal: true\n  seed: 1\n", 3, "device.seed", "conflicts with device.nominal"},
        BadCase{"device:\n  rho: {m: 1.6e-3}\n  seed: 1\n", 3, "device.seed", "conflicts with device.rho"},
        BadCase{"device:\n  nominal: true\n  rho: {}\n", 3, "device.rho", "conflicts with device.nominal"},
        BadCase{"device:\n  index: 3\n", 2, "device.index", "needs device.seed"},
        BadCase{"device:\n  nominal: false\n", 2, "device.nominal", "needs rho or seed"},
        BadCase{"device:\n  seed: abc\n", 2, "device.seed", "expected a non-negative integer, got 'abc'"},
        BadCase{"\n\ndevice: [1]\n", 3, "device", "expected a mapping"}));

INSTANTIATE_TEST_SUITE_P(
    Strategy, ConfigErrors,
    ::testing::Values(
        BadCase{"mapping: linear\n", 1, "mapping", "expected one of paper, stops, got 'linear'"},
        BadCase{"strategy:\n  adapted:\n    - 1\n    - 7\n", 4, "strategy.adapted[1]", "theta7 = R is measured"},
        BadCase{"strategy:\n  adapted: [1, 10]\n", 2, "strategy.adapted[1]", "set model.eddy: true"},
        BadCase{"model: {eddy: true}\nstrategy:\n  adapted: [1, 11]\n", 3, "strategy.adapted[1]", "in 1..10, got 11"},
        BadCase{"strategy:\n  adapted: [0]\n", 2, "strategy.adapted[0]", "in 1..10, got 0"},
        BadCase{"strategy:\n  adapted:\n    - 2\n    - 2\n", 4, "strategy.adapted[1]", "theta2 is listed twice"},
        BadCase{"strategy:\n  adapted: [1, 8]\n", 2, "strategy.adapted[1]", "only under mapping: stops"},
        BadCase{"strategy:\n  adapted: []\n", 2, "strategy.adapted", "at least one component"},
        BadCase{"strategy:\n  adapted: [1.5]\n", 2, "strategy.adapted[0]", "expected an integer"},
        BadCase{"strategy:\n  bounds: [0.5]\n", 2, "strategy.bounds", "expected 2 elements, got 1"},
        BadCase{"strategy:\n  bounds: [1.2, 2]\n", 2, "strategy.bounds", "need 0 < lower < 1 < upper"},
        BadCase{"strategy:\n  bounds: [0.5, 0.9]\n", 2, "strategy.bounds", "need 0 < lower < 1 < upper"},
        BadCase{"strategy:\n  bounds: [-1, 2]\n", 2, "strategy.bounds", "got [-1, 2]"},
        BadCase{"strategy:\n  bounds: 2\n", 2, "strategy.bounds", "expected a sequence"},
        BadCase{"strategy:\n  initial_step: 0\n", 2, "strategy.initial_step", "must be > 0"},
        BadCase{"strategy:\n  initial_step: 1.5\n", 2, "strategy.initial_step", "upper bound 2"},
        BadCase{"strategy:\n  id: 'nelder mead'\n", 2, "strategy.id", "must be a plugin id"},
        BadCase{"strategy:\n  options: 3\n", 2, "strategy.options", "expected a mapping, got '3'"},
        BadCase{"strategies:\n  - {id: a}\n  - {id: b, bounds: [2, 3]}\n", 3, "strategies[1].bounds", "need 0 <"},
        BadCase{"strategies:\n  - {bounds: [0.5, 2]}\n", 2, "strategies[0]", "missing key 'id'"},
        BadCase{"strategies:\n  - nelder_mead\n", 2, "strategies[0]", "expected a mapping"},
        BadCase{"strategies: 5\n", 1, "strategies", "expected a sequence"},
        BadCase{"strategy:\n  ids: x\n", 2, "strategy.ids", "did you mean 'id'?"}));

INSTANTIATE_TEST_SUITE_P(
    Model, ConfigErrors,
    ::testing::Values(
        BadCase{"model:\n  eddy: yes\n", 2, "model.eddy", "expected true or false"},
        BadCase{"model:\n  theta10_nominal: 1e-3\n", 2, "model.theta10_nominal", "model.eddy is false"},
        BadCase{"model:\n  eddy: true\n  theta10_nominal: -1e-3\n", 3, "model.theta10_nominal", "must be >= 0 S"},
        BadCase{"model:\n  eddy: true\n  theta10_scale: 0\n", 3, "model.theta10_scale", "must be > 0 S, got 0"},
        BadCase{"model:\n  eddy: true\n  theta10_bounds: [2, 1]\n", 3, "model.theta10_bounds", "0 <= lower < upper"},
        BadCase{"model:\n  eddy: true\n  theta10_nominal: 5e-3\n", 3, "model.theta10_bounds",
                "must contain the start"},
        BadCase{"model:\n  eddy: true\n  theta10_step: 0\n", 3, "model.theta10_step", "must be > 0 units"},
        BadCase{"model:\n  eddie: true\n", 2, "model.eddie", "unknown key (allowed: eddy,"},
        BadCase{"adequacy:\n  factor: 1\n", 2, "adequacy.factor", "must be > 1"},
        BadCase{"adequacy:\n  factor: 0.5\n", 2, "adequacy.factor", "must be > 1"},
        BadCase{"adequacy:\n  window: 0\n", 2, "adequacy.window", "at least 1"},
        BadCase{"adequacy:\n  sigma: -1e-3\n", 2, "adequacy.sigma", ">= 0 A"},
        BadCase{"adequacy:\n  sigma_min: -1e-3\n", 2, "adequacy.sigma_min", "must be >= 0 A"},
        BadCase{"adequacy:\n  sigma_max: 0\n", 2, "adequacy.sigma_max", "must be > 0 A"},
        BadCase{"adequacy:\n  sigma_min: 0.02\n  sigma_max: 0.01\n", 3, "adequacy.sigma_max",
                "must be >= sigma_min (0.02 A), got 0.01"},
        BadCase{"adequacy:\n  sigma_min: 0.02\n", 2, "adequacy.sigma_max", "must be >= sigma_min"},
        BadCase{"adequacy:\n  sigma_jump: 1\n", 2, "adequacy.sigma_jump", "must be > 1"},
        BadCase{"adequacy:\n  consistency_tolerance: 0\n", 2, "adequacy.consistency_tolerance", "must be > 0"},
        BadCase{"adequacy:\n  consistency_theta10: -1.0e-3\n", 2, "adequacy.consistency_theta10", "must be > 0 S"},
        BadCase{"adequacy:\n  converging_factor: 1\n", 2, "adequacy.converging_factor", "must be > 1"}));

INSTANTIATE_TEST_SUITE_P(
    Document, ConfigErrors,
    ::testing::Values(BadCase{"timelin:\n  t_p: 1e-3\n", 1, "timelin", "did you mean 'timeline'?"},
                      BadCase{"mapping: paper\ncolour: red\n", 2, "colour", "unknown key (allowed: device,"},
                      BadCase{"mapping: paper\n---\nmapping: stops\n", 3, "", "one YAML document"},
                      BadCase{"timeline:\n  t_p: [1, 2\nmapping: paper\n", 3, "", "YAML syntax error"},
                      BadCase{"- 1\n- 2\n", 1, "", "expected a mapping of device, timeline"}));

TEST(ConfigLoader, CollectsEveryErrorSortedByLine) {
  const ConfigLoad l = load_config_string(
      "plant:\n  substeps: 0\ntimeline:\n  f_s: fast\n  t_q: 1\nstrategy:\n  adapted: [7]\nzz: 1\n", "m.yaml");
  std::vector<std::pair<int, std::string>> got;
  for (const auto& e : l.errors) got.emplace_back(e.line, e.key);
  EXPECT_EQ(got, (std::vector<std::pair<int, std::string>>{{2, "plant.substeps"},
                                                            {4, "timeline.f_s"},
                                                            {5, "timeline.t_q"},
                                                            {7, "strategy.adapted[0]"},
                                                            {8, "zz"}}))
      << all(l);
  // message(): one line per error.
  const std::string message = l.message();
  EXPECT_EQ(std::count(message.begin(), message.end(), '\n'), 5) << message;
}

TEST(ConfigLoader, MissingOrUnreadableFile) {
  const std::string path = "/nonexistent/r2r/config.yaml";
  const ConfigLoad l = load_config_file(path);
  ASSERT_EQ(l.errors.size(), 1u);
  EXPECT_EQ(l.errors[0].file, path);
  EXPECT_EQ(l.errors[0].line, 0);
  EXPECT_EQ(l.errors[0].str(), path + ": cannot read config file: " + std::strerror(ENOENT));

  const ConfigLoad dir = load_config_file(kSource + "/configs");
  ASSERT_EQ(dir.errors.size(), 1u);
  EXPECT_NE(dir.errors[0].message.find(std::strerror(EISDIR)), std::string::npos) << dir.errors[0].str();
}

TEST(ConfigLoader, SyntaxErrorHasYamlCppsPosition) {
  const ConfigLoad l = load_config_string("timeline:\n  t_p: 1e-3\n  T: {a: 1\n", "syn.yaml");
  ASSERT_EQ(l.errors.size(), 1u) << all(l);
  EXPECT_EQ(l.errors[0].file, "syn.yaml");
  EXPECT_GE(l.errors[0].line, 3);
  EXPECT_NE(l.errors[0].message.find("YAML syntax error"), std::string::npos);
}

// --- devices -----------------------------------------------------------------------------------------------

TEST(ConfigDevice, PartialRhoTakesNominalForTheRest) {
  const ConfigLoad l = load_config_string("device:\n  rho: {m: 1.7e-3, R: 47}\n  z_max: 0.8e-3\n");
  ASSERT_TRUE(l.ok()) << all(l);
  EXPECT_EQ(l.config.device.kind, DeviceSpec::Kind::rho);
  Rho expected;
  expected.m = 1.7e-3;
  expected.R = 47;
  expected.z_max = 0.8e-3;
  expect_same_rho(l.config.device.resolve(), expected);
}

TEST(ConfigDevice, SeededDeviceIsTheMonteCarloDrawWithTheGivenStops) {
  const ConfigLoad l = load_config_string("device: {seed: 7, index: 12, z_max: 0.9e-3}\n");
  ASSERT_TRUE(l.ok()) << all(l);
  const Rho r = l.config.device.resolve();
  const Rho drawn = device_rho(7, 12);
  EXPECT_EQ(r.vector(), drawn.vector());  // the stops are not drawn (§8)
  EXPECT_EQ(r.z_max, 0.9e-3);
  EXPECT_NE(r.m, Rho::nominal().m);
  EXPECT_EQ(l.config.plant.noise_seed, 7u);
  EXPECT_EQ(l.config.plant.device_index, 12u);

  const ConfigLoad explicit_noise = load_config_string("device: {seed: 7}\nplant: {noise_seed: 0x2a}\n");
  ASSERT_TRUE(explicit_noise.ok()) << all(explicit_noise);
  EXPECT_EQ(explicit_noise.config.device.index, 0u);
  EXPECT_EQ(explicit_noise.config.plant.noise_seed, 42u);
}

TEST(ConfigDevice, NominalWithStops) {
  const ConfigLoad l = load_config_string("device: {nominal: true, z_min: 1e-5}\n");
  ASSERT_TRUE(l.ok()) << all(l);
  Rho expected;
  expected.z_min = 1e-5;
  expect_same_rho(l.config.device.resolve(), expected);
}

// --- strategies --------------------------------------------------------------------------------------------

TEST(ConfigStrategy, StrategiesListSideBySide) {
  const ConfigLoad l = load_config_string(
      "mapping: stops\nstrategies:\n  - {id: nelder_mead}\n  - {id: r2r_dm, options: {impact: first}}\n"
      "  - id: nlopt\n    adapted: [1, 9]\n    bounds: [0.8, 1.25]\n");
  ASSERT_TRUE(l.ok()) << all(l);
  ASSERT_EQ(l.config.strategies.size(), 3u);
  EXPECT_EQ(l.config.strategies[0].id, "nelder_mead");
  EXPECT_EQ(l.config.strategies[0].options_yaml, "");
  EXPECT_EQ(l.config.strategies[1].id, "r2r_dm");
  EXPECT_EQ(l.config.strategies[1].options_yaml, "{impact: first}\n");
  EXPECT_EQ(l.config.strategies[2].adapted, (std::vector<int>{1, 9}));
  EXPECT_EQ(l.config.strategies[2].bound_lower, 0.8);
  EXPECT_EQ(l.config.strategies[2].bound_upper, 1.25);
  EXPECT_EQ(l.config.strategy.id, "nelder_mead");  // `strategy` itself keeps its default
  EXPECT_EQ(l.config.position("strategies[2].bounds").line, 7);
}

TEST(ConfigStrategy, OptionsRoundTripThroughYamlText) {
  const std::string yaml =
      "strategy:\n  id: r2r_dm\n  options:\n    impact: first\n    weights: [1, 2.5, -3e-4]\n"
      "    nested: {a: 'x: y', b: [true, null]}\n    text: |\n      two\n      lines\n";
  const ConfigLoad l = load_config_string(yaml);
  ASSERT_TRUE(l.ok()) << all(l);
  const YAML::Node original = YAML::Load(yaml)["strategy"]["options"];
  const YAML::Node back = YAML::Load(l.config.strategy.options_yaml);
  EXPECT_TRUE(same_yaml(original, back)) << l.config.strategy.options_yaml;
  EXPECT_EQ(back["nested"]["a"].Scalar(), "x: y");
  EXPECT_EQ(back["text"].Scalar(), "two\nlines\n");
  // A different tree is not "the same": the comparison can fail.
  EXPECT_FALSE(same_yaml(original, YAML::Load("impact: max\n")));
}

// --- extension sections ------------------------------------------------------------------------------------

TEST(ConfigSections, KeptVerbatimWithLinesForTheirOwners) {
  const std::string yaml =
      "mapping: paper\n"               // 1
      "daemon:\n"                      // 2
      "  # the control socket\n"       // 3
      "  socket: /run/r2r/ctl.sock\n"  // 4
      "  sockt: 3\n"                   // 5
      "timeline:\n"                    // 6
      "  t_p: 2e-3\n"                  // 7
      "run: {operations: 600, x: .nan}\n"  // 8
      "experiment:\n"                  // 9
      "  - a\n";                       // 10
  const ConfigLoad l = load_config_string(yaml, "r2rd.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  const Config& c = l.config;
  EXPECT_EQ(c.section_line("daemon"), 2);
  EXPECT_EQ(c.section_line("run"), 8);
  EXPECT_EQ(c.section_line("experiment"), 9);
  EXPECT_EQ(c.section_line("montecarlo"), 0);
  EXPECT_EQ(c.sections.count("montecarlo"), 0u);
  EXPECT_EQ(c.sections.at("daemon"), "\n  # the control socket\n  socket: /run/r2r/ctl.sock\n  sockt: 3\n");
  EXPECT_EQ(c.sections.at("run"), "     {operations: 600, x: .nan}\n");

  // The daemon parses its section with the same reader; errors name this file's lines and columns.
  YamlContext ctx(section_source(c, "daemon"));
  YAML::Node root;
  ASSERT_TRUE(parse_yaml(c.sections.at("daemon"), ctx, &root));
  const MapReader daemon(root, "daemon", {"socket", "state_dir"}, ctx);
  std::string socket;
  EXPECT_TRUE(daemon.read("socket", &socket));
  EXPECT_EQ(socket, "/run/r2r/ctl.sock");
  ASSERT_EQ(ctx.errors().size(), 1u);
  EXPECT_EQ(ctx.errors()[0].str(),
            "r2rd.yaml:5:3: daemon.sockt: unknown key; did you mean 'socket'? (allowed: socket, state_dir)");

  YamlContext run_ctx(section_source(c, "run"));
  ASSERT_TRUE(parse_yaml(c.sections.at("run"), run_ctx, &root));
  const MapReader run(root, "run", {"operations", "x"}, run_ctx);
  double x = 0;
  EXPECT_FALSE(run.read("x", &x));
  ASSERT_EQ(run_ctx.errors().size(), 1u);
  EXPECT_EQ(run_ctx.errors()[0].line, 8);
  EXPECT_EQ(run_ctx.errors()[0].column, 27);  // where ".nan" is in the file
}

// --- robustness --------------------------------------------------------------------------------------------

TEST(ConfigLoader, NoExceptionEscapesForGarbage) {
  const std::vector<std::string> garbage = {
      ":", "[[[[", "{a: [}", "\t\tx: 1", "- - - -", "!!binary zzz", "&a [*a]", "*unknown", "a: !!int x",
      std::string(5000, '['), std::string(5000, '{'), std::string("\0\x01\xff\xfe", 4), "%YAML 9.9\n---\n",
      "? [a]\n: b\n", "device: {rho: {m: [1, {x: 2}]}}", "device: {rho: [m]}", "strategy: {options: [1]}",
      "daemon: &d {a: 1}\nrun: *d\n", "timeline: {t_p: 1e-3, t_p: 2e-3}", "\xef\xbb\xbf" "mapping: paper\n",
      "mapping: [paper]", "mapping: !!str 3", "strategies: [{id: a, adapted: [[1]]}]", "device: {seed: 1e3}",
      "? |\n  block key\n: 1\n", "timeline:\n\t- 1\n"};
  for (const auto& g : garbage) {
    ConfigLoad l;
    EXPECT_NO_THROW(l = load_config_string(g, "g.yaml")) << g;
    for (const auto& e : l.errors) EXPECT_EQ(e.file, "g.yaml");
  }
  EXPECT_FALSE(load_config_string(std::string(5000, '['), "g.yaml").ok());
  EXPECT_FALSE(load_config_string("? [a]\n: b\n", "g.yaml").ok());
}

TEST(ConfigLoader, NoExceptionEscapesForMutatedNominal) {
  const std::string nominal = read_text(kSource + "/configs/nominal.yaml");
  ASSERT_FALSE(nominal.empty());
  std::mt19937 rng(12345);
  const std::string alphabet = ":-[]{}#&*!|>'\"\n\t ,?%@`0123456789.eE+abc";
  int rejected = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string s = nominal;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < edits; ++k) {
      const std::size_t pos = rng() % s.size();
      switch (rng() % 3) {
        case 0: s[pos] = alphabet[rng() % alphabet.size()]; break;
        case 1: s.erase(pos, 1 + rng() % 8); break;
        default: s.insert(pos, 1, alphabet[rng() % alphabet.size()]); break;
      }
    }
    ConfigLoad l;
    ASSERT_NO_THROW(l = load_config_string(s, "mut.yaml")) << s;
    rejected += l.ok() ? 0 : 1;
  }
  EXPECT_GT(rejected, 100);  // most edits break something, and each of those must be reported
}

// --- docs/config.md ----------------------------------------------------------------------------------------

// key -> default cell of every row "| `key` | type | unit | `default` | range | meaning |".
std::map<std::string, std::string> documented_keys() {
  std::map<std::string, std::string> keys;
  std::istringstream in(read_text(kSource + "/docs/config.md"));
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("| `", 0) != 0) continue;
    std::vector<std::string> cells;
    std::stringstream row(line.substr(1));
    for (std::string cell; std::getline(row, cell, '|');) {
      const auto b = cell.find_first_not_of(' '), e = cell.find_last_not_of(' ');
      cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
    }
    auto strip = [](std::string s) {
      s.erase(std::remove(s.begin(), s.end(), '`'), s.end());
      return s;
    };
    EXPECT_GE(cells.size(), 6u) << line;
    if (cells.size() >= 4) keys[strip(cells[0])] = strip(cells[3]);
  }
  return keys;
}

TEST(ConfigDocs, EveryDocumentedKeyIsInTheSchemaAndViceVersa) {
  const auto documented = documented_keys();
  ASSERT_GT(documented.size(), 40u);
  const std::set<std::string> schema(config_keys().begin(), config_keys().end());
  for (const auto& [key, _] : documented) EXPECT_EQ(schema.count(key), 1u) << "documented, not accepted: " << key;
  for (const auto& key : schema) EXPECT_EQ(documented.count(key), 1u) << "accepted, not documented: " << key;
}

TEST(ConfigDocs, DocumentedDefaultsAreThoseOfDefaultsHpp) {
  const auto doc = documented_keys();
  const Rho nom = Rho::nominal();
  const std::map<std::string, double> expected = {
      {"timeline.t_p", defaults::kPreFluxDuration},
      {"timeline.T", defaults::kMotionDuration},
      {"timeline.t_f", defaults::kWindow},
      {"timeline.f_s", defaults::kSampleRate},
      {"timeline.margin", defaults::kHoldMargin},
      {"timeline.margin_ramp", defaults::kHoldRampDuration},
      {"supply.u_min", defaults::kSupplyMin},
      {"supply.u_max", defaults::kSupplyMax},
      {"pull_in.rated_voltage", defaults::kRatedVoltage},
      {"pull_in.max_duration", defaults::kPullInMaxDuration},
      {"pull_in.driver_pulse", defaults::kDriverPullInPulse},
      {"plant.contact.restitution", defaults::kRestitution},
      {"plant.contact.sticking_speed", defaults::kStickingSpeed},
      {"plant.contact.resolution", defaults::kContactResolution},
      {"plant.contact.near_gap", defaults::kNearGap},
      {"plant.sensor.adc_bits", defaults::kAdcBits},
      {"plant.sensor.adc_range", defaults::kAdcRange},
      {"plant.substeps", SimOptions{}.substeps},
      {"plant.rtol", SimOptions{}.rtol},
      {"plant.flux_loop.kp", defaults::kFluxLoopKp},
      {"plant.flux_loop.ki", defaults::kFluxLoopKi},
      {"strategy.initial_step", defaults::kSimplexStep},
      {"model.theta10_nominal", ModelOptions{}.theta10_nominal},
      {"model.theta10_scale", defaults::kTheta10Scale},
      {"model.theta10_step", defaults::kTheta10Step},
      {"adequacy.factor", AdequacyOptions{}.factor},
      {"adequacy.window", AdequacyOptions{}.window},
      {"adequacy.warmup", AdequacyOptions{}.warmup},
      {"adequacy.numerical_floor", AdequacyOptions{}.numerical_floor},
      {"adequacy.converging_factor", AdequacyOptions{}.converging_factor},
      {"adequacy.sigma_min", AdequacyOptions{}.sigma_min},
      {"adequacy.sigma_max", AdequacyOptions{}.sigma_max},
      {"adequacy.sigma_jump", AdequacyOptions{}.sigma_jump},
      {"adequacy.consistency_tolerance", AdequacyOptions{}.consistency_tolerance},
      {"adequacy.consistency_theta10", AdequacyOptions{}.consistency_theta10},
      {"device.z_min", nom.z_min},
      {"device.z_max", nom.z_max},
  };
  for (const auto& [key, value] : expected) {
    ASSERT_EQ(doc.count(key), 1u) << key;
    char* end = nullptr;
    const double documented = std::strtod(doc.at(key).c_str(), &end);
    EXPECT_EQ(*end, '\0') << key << ": " << doc.at(key);
    EXPECT_DOUBLE_EQ(documented, value) << key;
  }
  for (std::size_t j = 0; j < Rho::kDrawn; ++j) {
    const std::string key = std::string("device.rho.") + Rho::names()[j];
    EXPECT_DOUBLE_EQ(std::strtod(doc.at(key).c_str(), nullptr), nom.vector()[j]) << key;
  }
  EXPECT_EQ(doc.at("strategy.bounds"), "[" + std::string("0.5, 2.0") + "]");
  EXPECT_DOUBLE_EQ(defaults::kBoundLower, 0.5);
  EXPECT_DOUBLE_EQ(defaults::kBoundUpper, 2.0);
  EXPECT_EQ(doc.at("model.theta10_bounds"), "[0, 4]");
  EXPECT_DOUBLE_EQ(defaults::kTheta10BoundLower, 0.0);
  EXPECT_DOUBLE_EQ(defaults::kTheta10BoundUpper, 4.0);
  EXPECT_EQ(doc.at("model.eddy"), "false");
  EXPECT_FALSE(ModelOptions{}.eddy);
  EXPECT_EQ(doc.at("mapping"), to_string(Config{}.mapping));
  EXPECT_EQ(doc.at("actuation"), to_string(Config{}.actuation));
  EXPECT_EQ(doc.at("reading"), to_string(Config{}.reading));
  EXPECT_EQ(doc.at("plant.integrator"), to_string(SimOptions{}.integrator));
  EXPECT_EQ(doc.at("strategy.id"), StrategySpec{}.id);
}

// The fenced block that follows `after` in docs/config.md, and the one after it.
std::pair<std::string, std::string> doc_blocks_after(const std::string& after) {
  const std::string doc = read_text(kSource + "/docs/config.md");
  std::vector<std::string> blocks;
  std::size_t at = doc.find(after);
  while (at != std::string::npos && blocks.size() < 2) {
    const auto open = doc.find("```", at);
    if (open == std::string::npos) break;
    const auto body = doc.find('\n', open) + 1;
    const auto close = doc.find("```", body);
    if (close == std::string::npos) break;
    blocks.push_back(doc.substr(body, close - body));
    at = close + 3;
  }
  blocks.resize(2);
  return {blocks[0], blocks[1]};
}

TEST(ConfigDocs, ErrorExampleIsWhatTheLoaderPrints) {
  const auto [yaml, printed] = doc_blocks_after("## Errors");
  ASSERT_NE(yaml.find("timeline:"), std::string::npos) << yaml;
  EXPECT_EQ(load_config_string(yaml, "r2r.yaml").message(), printed);
}

}  // namespace
}  // namespace r2r
