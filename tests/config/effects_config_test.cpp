// plant.effects (§11): every key read, the realistic preset and its overrides, bad input refused at load with
// file:line, key, value and the allowed range, and the canonical description of the effects.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "r2r/config/config.hpp"
#include "r2r/plant/effects.hpp"

namespace r2r {
namespace {

const std::string kSource = R2R_SOURCE_DIR;

std::string all(const ConfigLoad& l) { return l.message(); }

TEST(EffectsConfig, NoneByDefault) {
  const ConfigLoad l = load_config_string("", "empty.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  EXPECT_FALSE(l.config.plant.effects.any());
  EXPECT_EQ(effects_text(l.config.plant), "none");
  EXPECT_EQ(effects_json(l.config.plant), "\"none\"");
  for (const char* f : {"paper.yaml", "stops.yaml", "nominal.yaml", "r2rd.yaml", "r2rd-dm.yaml", "paper-stops.yaml"}) {
    const ConfigLoad c = load_config_file(kSource + "/configs/" + f);
    ASSERT_TRUE(c.ok()) << f << ": " << all(c);
    EXPECT_EQ(effects_text(c.config.plant), "none") << f;
  }
}

TEST(EffectsConfig, EveryKeyIsReadIntoItsField) {
  const ConfigLoad l = load_config_string(R"(supply: {u_min: -40, u_max: 40}
plant:
  effects:
    eddy: {epsilon: 0.01}
    gap: {kappa: 0.05}
    drift:
      alpha_cu: 4.0e-3
      temperature: [[1, 0], [10, 20]]
      steps: [{operation: 5, parameter: R_g0, relative: -0.02}, {operation: 7, parameter: k_s, relative: 0.01}]
    driver: {gain: 0.98, drop: 0.2, lag: 2.0e-6}
    current_sensor: {gain: 1.02, offset: 1.0e-3, cutoff: 50000, delay: 1}
    impact_sensor: {sigma_r: 0.2, sigma_f: 0.005}
)",
                                          "every.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  const PlantEffects& e = l.config.plant.effects;
  EXPECT_EQ(e.dynamics.eddy_epsilon, 0.01);
  EXPECT_EQ(e.dynamics.gap_kappa, 0.05);
  EXPECT_EQ(e.drift.alpha_cu, 4.0e-3);
  ASSERT_EQ(e.drift.temperature.size(), 2u);
  EXPECT_EQ(e.drift.temperature[1].operation, 10);
  EXPECT_EQ(e.drift.temperature[1].delta_T, 20.0);
  ASSERT_EQ(e.drift.steps.size(), 2u);
  EXPECT_EQ(e.drift.steps[0].operation, 5);
  EXPECT_EQ(e.drift.steps[0].component, 5);  // R_g0
  EXPECT_EQ(e.drift.steps[0].relative, -0.02);
  EXPECT_EQ(e.drift.steps[1].component, 1);  // k_s
  EXPECT_EQ(e.driver.gain, 0.98);
  EXPECT_EQ(e.driver.drop, 0.2);
  EXPECT_EQ(e.driver.lag, 2.0e-6);
  EXPECT_EQ(e.current_sensor.gain, 1.02);
  EXPECT_EQ(e.current_sensor.offset, 1.0e-3);
  EXPECT_EQ(e.current_sensor.cutoff, 50000);
  EXPECT_EQ(e.current_sensor.delay, 1);
  EXPECT_EQ(e.impact_sensor.sigma_r, 0.2);
  EXPECT_EQ(e.impact_sensor.sigma_f, 0.005);
  EXPECT_EQ(l.config.plant.supply.u_max, 40);  // the driver clips to the config's supply
  EXPECT_EQ(effects_text(l.config.plant),
            "driver(gain=0.98, drop=0.2, lag=2e-06) eddy(epsilon=0.01) gap(kappa=0.05) drift(alpha_cu=0.004, "
            "temperature=1:0/10:20, steps=R_g0@5:-0.02/k_s@7:0.01) current_sensor(gain=1.02, offset=0.001, "
            "cutoff=50000, delay=1) impact_sensor(sigma_r=0.2, sigma_f=0.005)");
  EXPECT_EQ(effects_json(l.config.plant),
            "{\"driver\": {\"gain\": 0.98, \"drop\": 0.2, \"lag\": 2e-06}, \"eddy\": {\"epsilon\": 0.01}, \"gap\": "
            "{\"kappa\": 0.05}, \"drift\": {\"alpha_cu\": 0.004, \"temperature\": \"1:0/10:20\", \"steps\": "
            "\"R_g0@5:-0.02/k_s@7:0.01\"}, \"current_sensor\": {\"gain\": 1.02, \"offset\": 0.001, \"cutoff\": 50000, "
            "\"delay\": 1}, \"impact_sensor\": {\"sigma_r\": 0.2, \"sigma_f\": 0.005}}");
}

TEST(EffectsConfig, RealisticPresetIsTheBundleOfTheCaseStudy) {
  const ConfigLoad l = load_config_string("plant: {effects: {preset: realistic}}\n", "r.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  const SimOptions& o = l.config.plant;
  EXPECT_EQ(o.effects.dynamics.eddy_epsilon, 0.03);
  EXPECT_EQ(o.effects.dynamics.gap_kappa, 0.02);
  EXPECT_EQ(o.sensor.current_sigma, 1e-3);
  EXPECT_TRUE(o.sensor.adc);
  EXPECT_EQ(o.sensor.adc_bits, 12);
  EXPECT_EQ(o.sensor.adc_range, 1.0);
  EXPECT_EQ(o.effects.current_sensor.cutoff, 50e3);
  EXPECT_EQ(o.effects.current_sensor.gain, 1.01);
  EXPECT_EQ(o.effects.driver.drop, 0.3);
  EXPECT_EQ(o.effects.driver.gain, 1.0);
  EXPECT_EQ(o.effects.impact_sensor.sigma_r, 0.1);
  EXPECT_EQ(o.effects.impact_sensor.sigma_f, 0.01);
  ASSERT_EQ(o.effects.drift.temperature.size(), 4u);
  EXPECT_EQ(o.effects.drift.temperature[1].operation, 200);
  EXPECT_EQ(o.effects.drift.temperature[1].delta_T, 40.0);
  EXPECT_TRUE(o.effects.drift.steps.empty());
  EXPECT_EQ(effects_text(o),
            "driver(drop=0.3) eddy(epsilon=0.03) gap(kappa=0.02) drift(alpha_cu=0.00393, "
            "temperature=1:0/200:40/400:40/600:0) current_sensor(gain=1.01, cutoff=50000) current_noise(sigma=0.001) "
            "adc(bits=12, range=1) impact_sensor(sigma_r=0.1, sigma_f=0.01)");
}

TEST(EffectsConfig, ExplicitKeysOverrideThePresetWhereverTheyAreWritten) {
  // The preset is applied first whatever the order of the keys in the file.
  const ConfigLoad l = load_config_string(R"(plant:
  sensor: {adc: false, current_sigma: 2.0e-3}
  effects:
    eddy: {epsilon: 0.05}
    preset: realistic
    drift: {temperature: []}
)",
                                          "o.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  const SimOptions& o = l.config.plant;
  EXPECT_EQ(o.effects.dynamics.eddy_epsilon, 0.05);
  EXPECT_EQ(o.effects.dynamics.gap_kappa, 0.02);
  EXPECT_FALSE(o.sensor.adc);
  EXPECT_EQ(o.sensor.current_sigma, 2.0e-3);
  EXPECT_FALSE(o.effects.drift.active());
}

TEST(EffectsConfig, ShippedRealisticConfigLoads) {
  const ConfigLoad l = load_config_file(kSource + "/configs/realistic.yaml");
  ASSERT_TRUE(l.ok()) << all(l);
  EXPECT_EQ(l.config.mapping, Mapping::stops);
  SimOptions bundle;
  apply_preset(EffectsPreset::realistic, &bundle);
  EXPECT_EQ(effects_text(l.config.plant), effects_text(bundle));
}

struct Bad {
  std::string yaml;
  int line;
  std::string key;
  std::string message;  // substring
};

class EffectsErrors : public ::testing::TestWithParam<Bad> {};

TEST_P(EffectsErrors, NameFileLineKeyValueAndRange) {
  const Bad& b = GetParam();
  const ConfigLoad l = load_config_string(b.yaml, "bad.yaml");
  ASSERT_FALSE(l.ok()) << b.yaml;
  const auto it = std::find_if(l.errors.begin(), l.errors.end(), [&](const ConfigError& e) {
    return e.key == b.key && e.message.find(b.message) != std::string::npos;
  });
  ASSERT_NE(it, l.errors.end()) << "wanted " << b.key << ": ..." << b.message << "...\ngot:\n" << all(l);
  EXPECT_EQ(it->line, b.line) << it->str();
  EXPECT_EQ(it->file, "bad.yaml");
}

INSTANTIATE_TEST_SUITE_P(
    Table, EffectsErrors,
    ::testing::Values(
        Bad{"plant:\n  effects:\n    eddy: {epsilon: 1.5}\n", 3, "plant.effects.eddy.epsilon",
            "must be in [0, 1], got 1.5"},
        Bad{"plant:\n  effects:\n    gap:\n      kappa: -0.1\n", 4, "plant.effects.gap.kappa",
            "must be in [0, 1], got -0.1"},
        Bad{"plant:\n  effects:\n    preset: lab\n", 3, "plant.effects.preset", "expected one of none, realistic"},
        Bad{"plant:\n  effects:\n    edy: {epsilon: 0.1}\n", 3, "plant.effects.edy", "did you mean 'eddy'"},
        Bad{"plant:\n  effects:\n    driver: {gain: 3}\n", 3, "plant.effects.driver.gain",
            "must be in [0.5, 1.5], got 3"},
        Bad{"plant:\n  effects:\n    driver:\n      lag: 0.01\n", 4, "plant.effects.driver.lag",
            "must be in [0, 1e-3] s, got 0.01"},
        Bad{"plant:\n  effects:\n    current_sensor: {delay: 200}\n", 3, "plant.effects.current_sensor.delay",
            "200"},
        Bad{"timeline: {t_f: 0.5e-3, t_p: 0.1e-3, T: 0.3e-3, margin_ramp: 0.05e-3}\nplant:\n  effects:\n"
            "    current_sensor: {delay: 60}\n",
            4, "plant.effects.current_sensor.delay", "60 samples must be shorter than the window of 50 samples"},
        Bad{"plant:\n  effects:\n    current_sensor: {cutoff: -5}\n", 3, "plant.effects.current_sensor.cutoff",
            "must be in [0, 1e7] Hz, got -5"},
        Bad{"plant:\n  effects:\n    drift:\n      temperature: [[1, 0], [1, 5]]\n", 4,
            "plant.effects.drift.temperature[1]", "operations must increase"},
        Bad{"plant:\n  effects:\n    drift:\n      temperature: [[1, 0, 3]]\n", 4, "plant.effects.drift.temperature[0]",
            "expected [operation, delta_T]"},
        Bad{"plant:\n  effects:\n    drift:\n      steps:\n        - {operation: 3, parameter: spring, relative: 0.1}\n", 5,
            "plant.effects.drift.steps[0].parameter", "got 'spring'"},
        Bad{"plant:\n  effects:\n    drift:\n      steps:\n        - {operation: 3, relative: 0.1}\n", 5,
            "plant.effects.drift.steps[0]", "missing key 'parameter'"},
        Bad{"device: {z_max: 0.01}\nplant:\n  effects:\n    drift:\n      steps:\n"
            "        - {operation: 3, parameter: z_s, relative: -0.5}\n",
            6, "plant.effects.drift.steps[0]", "the device after this step is not physical: z_s"},
        Bad{"plant:\n  sensor: {impact_sensor: false}\n  effects:\n    impact_sensor: {sigma_r: 0.1}\n", 4,
            "plant.effects.impact_sensor", "needs plant.sensor.impact_sensor: true"}));

}  // namespace
}  // namespace r2r
