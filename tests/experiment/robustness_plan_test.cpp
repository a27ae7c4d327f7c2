// The robustness sweep's plan (case study §11): which cells a section makes, what each cell's config is, bad
// input reported at the sweep file's own lines, and the noise floor J_noise against a direct computation.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/config/config.hpp"
#include "r2r/experiment/robustness_plan.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

struct Loaded {
  Config config;
  RobustnessPlan plan;
  std::vector<ConfigError> errors;
  std::string message() const {
    std::string s;
    for (const ConfigError& e : errors) s += e.str() + "\n";
    return s;
  }
};

Loaded plan_of(const std::string& yaml, const RobustnessOverrides& overrides = {}) {
  Loaded out;
  ConfigLoad l = load_config_string(yaml, "sweep.yaml");
  if (!l.ok()) {
    out.errors = l.errors;
    return out;
  }
  out.config = l.config;
  out.errors = read_robustness_plan(out.config, yaml, overrides, &out.plan);
  return out;
}

// The base: stops mapping and a strategy default that every variant inherits.
const std::string kBase =
    "mapping: stops\n"
    "strategy:\n"
    "  bounds: [0.6, 1.8]\n";

const std::string kPlan = kBase +
    "robustness:\n"
    "  devices: 7\n"
    "  operations: 40\n"
    "  seed: 3\n"
    "  chunk_devices: 2\n"
    "  effects:\n"
    "    - name: eddy\n"
    "      key: plant.effects.eddy.epsilon\n"
    "      values: [0.01, 0.05]\n"
    "    - name: filter\n"
    "      unit: us\n"
    "      points:\n"
    "        - {value: 3.2, label: 50kHz, set: {plant: {effects: {current_sensor: {cutoff: 50000}}}}}\n"
    "    - name: sensor_gain\n"
    "      key: plant.effects.current_sensor.gain\n"
    "      values: [0.98]\n"
    "      baseline_value: 1\n"
    "      read: [20]\n"
    "  bundles:\n"
    "    - {name: realistic, set: {plant: {effects: {preset: realistic}}}}\n"
    "  strategies:\n"
    "    - {label: im, strategy: {id: nelder_mead}}\n"
    "    - label: dm_sensor\n"
    "      strategy: {id: r2r_dm, options: {impact: first}}\n"
    "      devices: 5\n"
    "      operations: 30\n"
    "      read: [10]\n"
    "      set: {plant: {effects: {impact_sensor: {sigma_r: 0.1, sigma_f: 0.01}}}}\n"
    "  comparisons:\n"
    "    - {im: im, dm: dm_sensor}\n";

const RobustnessCell& cell(const RobustnessPlan& plan, const std::string& name) {
  for (const RobustnessCell& c : plan.cells)
    if (c.name == name) return c;
  ADD_FAILURE() << "no cell " << name;
  return plan.cells.front();
}

TEST(RobustnessPlan, EveryPlantTimesEveryStrategyPointMajor) {
  const Loaded l = plan_of(kPlan);
  ASSERT_TRUE(l.errors.empty()) << l.message();
  const RobustnessPlan& p = l.plan;
  std::vector<std::string> points;
  for (const RobustnessPoint& x : p.points) points.push_back(x.name);
  EXPECT_EQ(points, (std::vector<std::string>{"baseline", "eddy-0.01", "eddy-0.05", "filter-50kHz",
                                              "sensor_gain-0.98", "realistic"}));
  ASSERT_EQ(p.cells.size(), 12u);
  for (std::size_t c = 0; c < p.cells.size(); ++c) {
    EXPECT_EQ(p.cells[c].point, c / 2);
    EXPECT_EQ(p.cells[c].variant, c % 2);
    EXPECT_EQ(p.cells[c].name, points[c / 2] + "/" + (c % 2 == 0 ? "im" : "dm_sensor"));
  }
  ASSERT_EQ(p.effects.size(), 3u);
  EXPECT_EQ(p.effects[0].points, (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(p.effects[1].axis, "filter [us]");
  EXPECT_DOUBLE_EQ(p.points[3].magnitude, 3.2);
  EXPECT_EQ(p.effects[2].baseline_magnitude, 1.0);
  ASSERT_EQ(p.bundles.size(), 1u);
  EXPECT_EQ(p.bundles[0].point, 5u);
  ASSERT_EQ(p.comparisons.size(), 1u);
  EXPECT_EQ(p.comparisons[0].im, 0u);
  EXPECT_EQ(p.comparisons[0].dm, 1u);
  EXPECT_EQ(p.baseline_point(), 0u);
}

TEST(RobustnessPlan, ACellIsTheBaseWithItsPlantAndItsStrategyMergedIn) {
  const Loaded l = plan_of(kPlan);
  ASSERT_TRUE(l.errors.empty()) << l.message();
  const RobustnessPlan& p = l.plan;
  // The effect's magnitude, and nothing else of §11.
  const Config& eddy = cell(p, "eddy-0.05/im").config;
  EXPECT_EQ(eddy.plant.effects.dynamics.eddy_epsilon, 0.05);
  EXPECT_EQ(cell(p, "eddy-0.01/im").config.plant.effects.dynamics.eddy_epsilon, 0.01);  // each point its own
  EXPECT_EQ(cell(p, "eddy-0.01/dm_sensor").config.plant.effects.dynamics.eddy_epsilon, 0.01);
  EXPECT_EQ(eddy.plant.effects.dynamics.gap_kappa, 0.0);
  EXPECT_FALSE(eddy.plant.effects.impact_sensor.active());
  EXPECT_EQ(eddy.mapping, Mapping::stops);
  // The variant's own overlay only in its cells; on top of the point's.
  const Config& dm = cell(p, "eddy-0.05/dm_sensor").config;
  EXPECT_EQ(dm.plant.effects.dynamics.eddy_epsilon, 0.05);
  EXPECT_EQ(dm.plant.effects.impact_sensor.sigma_r, 0.1);
  EXPECT_EQ(dm.plant.effects.impact_sensor.sigma_f, 0.01);
  EXPECT_FALSE(cell(p, "baseline/im").config.plant.effects.any());
  EXPECT_EQ(cell(p, "filter-50kHz/im").config.plant.effects.current_sensor.cutoff, 50000.0);
  // The bundle is the preset.
  const Config& bundle = cell(p, "realistic/im").config;
  EXPECT_EQ(bundle.plant.effects.dynamics.eddy_epsilon, 0.03);
  EXPECT_EQ(bundle.plant.sensor.current_sigma, 1.0e-3);
  EXPECT_TRUE(bundle.plant.sensor.adc);
  // The strategy: the base's defaults with the variant's keys, as the one strategy of the cell's Monte Carlo.
  ASSERT_EQ(dm.strategies.size(), 1u);
  EXPECT_EQ(dm.strategies[0].id, "r2r_dm");
  EXPECT_EQ(dm.strategies[0].bound_lower, 0.6);
  EXPECT_EQ(dm.strategies[0].bound_upper, 1.8);
  EXPECT_NE(dm.strategies[0].options_yaml.find("impact: first"), std::string::npos) << dm.strategies[0].options_yaml;
  EXPECT_EQ(dm.strategy.id, "r2r_dm");
  // N, S, the variant's K and label; its reads with the effect's (those within K), K last.
  const RobustnessCell& c = cell(p, "sensor_gain-0.98/dm_sensor");
  EXPECT_EQ(c.settings.devices, 5u);  // the variant's own N: the first 5 of the sweep's 7
  EXPECT_EQ(cell(p, "sensor_gain-0.98/im").settings.devices, 7u);
  EXPECT_EQ(c.settings.seed, 3u);
  EXPECT_EQ(c.settings.chunk_devices, 2u);
  EXPECT_EQ(c.settings.operations, 30);
  EXPECT_EQ(c.settings.labels, (std::vector<std::string>{"dm_sensor"}));
  EXPECT_EQ(c.reads, (std::vector<int>{10, 20, 30}));
  EXPECT_EQ(cell(p, "baseline/dm_sensor").reads, (std::vector<int>{10, 30}));
  EXPECT_EQ(cell(p, "baseline/im").reads, (std::vector<int>{40}));
  EXPECT_EQ(c.config.plant.effects.current_sensor.gain, 0.98);
  // Its config text is a config of its own: loading it again gives the same cell.
  ConfigLoad again = load_config_string(c.config_text, "cell.yaml");
  ASSERT_TRUE(again.ok()) << again.message() << c.config_text;
  EXPECT_EQ(again.config.plant.effects.current_sensor.gain, 0.98);
  EXPECT_EQ(again.config.section_line("montecarlo") > 0, true);
  EXPECT_EQ(again.config.sections.count("robustness"), 0u);
}

TEST(RobustnessPlan, OverridesChangeEveryCell) {
  RobustnessOverrides o;
  o.devices = 3;
  o.operations = 15;
  o.seed = 9;
  const Loaded l = plan_of(kPlan, o);
  ASSERT_TRUE(l.errors.empty()) << l.message();
  for (const RobustnessCell& c : l.plan.cells) {
    EXPECT_EQ(c.settings.devices, 3u);
    EXPECT_EQ(c.settings.operations, 15);
    EXPECT_EQ(c.settings.seed, 9u);
    EXPECT_EQ(c.reads.back(), 15);
    for (int k : c.reads) EXPECT_LE(k, 15);
  }
  EXPECT_EQ(cell(l.plan, "baseline/dm_sensor").reads, (std::vector<int>{10, 15}));
}

// docs/config.md documents the section in its own table (rows "| robustness.<key> |"): exactly robustness_keys().
TEST(RobustnessPlan, DocumentedInConfigMd) {
  std::ifstream in(std::string(R2R_SOURCE_DIR) + "/docs/config.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  const auto start = doc.find("### robustness");
  ASSERT_NE(start, std::string::npos) << "docs/config.md has no '### robustness' section";
  const auto end = doc.find("\n#", start + 1);
  std::istringstream section(doc.substr(start, end - start));
  std::vector<std::string> documented;
  for (std::string line; std::getline(section, line);) {
    if (line.rfind("| robustness.", 0) != 0) continue;
    const auto bar = line.find('|', 2);
    std::string key = line.substr(2, bar - 2);
    key.erase(key.find_last_not_of(' ') + 1);
    documented.push_back(key.substr(std::string("robustness.").size()));
  }
  std::vector<std::string> keys = robustness_keys();
  EXPECT_EQ(documented, keys);
}

// The position of the first error, as "line:column".
std::string where(const Loaded& l) {
  if (l.errors.empty()) return "no error";
  return std::to_string(l.errors[0].line) + ":" + std::to_string(l.errors[0].column);
}

TEST(RobustnessPlanErrors, AMagnitudeOutOfRangeIsReportedAtItsValue) {
  const std::string yaml = kBase +
                           "robustness:\n"
                           "  effects:\n"
                           "    - name: eddy\n"
                           "      key: plant.effects.eddy.epsilon\n"
                           "      values: [0.01, 1.5]\n"  // line 8, 1.5 at column 22
                           "  strategies:\n"
                           "    - {label: im, strategy: {id: nelder_mead}}\n"
                           "    - {label: dm, strategy: {id: r2r_dm}}\n";
  const Loaded l = plan_of(yaml);
  ASSERT_EQ(l.errors.size(), 1u) << l.message();  // once, not once per strategy
  const ConfigError& e = l.errors[0];
  EXPECT_EQ(e.file, "sweep.yaml");
  EXPECT_EQ(where(l), "8:22");
  EXPECT_EQ(e.key, "robustness.effects[0].values[1]");
  EXPECT_NE(e.message.find("plant.effects.eddy.epsilon: must be in [0, 1], got 1.5"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("(cell eddy-1.5/im; also in 1 more cell)"), std::string::npos) << e.message;
}

TEST(RobustnessPlanErrors, AnOverlaysKeysAndCombinationsAreReportedWhereTheyAreWritten) {
  // A typo in a point's overlay; an impact-sensor noise on a plant without impact sensor (a combination the
  // plant refuses, set by a strategy's overlay on the base's sensor).
  const std::string yaml = "mapping: stops\nplant:\n  sensor: {impact_sensor: false}\n"
                           "robustness:\n"
                           "  effects:\n"
                           "    - name: gap\n"
                           "      points:\n"
                           "        - {value: 0.1, set: {plant: {effects: {gap: {kapa: 0.1}}}}}\n"  // line 8
                           "  strategies:\n"
                           "    - label: dm\n"
                           "      strategy: {id: r2r_dm}\n"
                           "      set: {plant: {effects: {impact_sensor: {sigma_f: 0.01}}}}\n";  // line 12
  const Loaded l = plan_of(yaml);
  ASSERT_FALSE(l.errors.empty());
  const std::string m = l.message();
  EXPECT_NE(m.find("sweep.yaml:8:"), std::string::npos) << m;
  EXPECT_NE(m.find("robustness.effects[0].points[0].set.plant.effects.gap.kapa: plant.effects.gap.kapa: unknown key"),
            std::string::npos) << m;
  EXPECT_NE(m.find("did you mean 'kappa'"), std::string::npos) << m;
  EXPECT_NE(m.find("sweep.yaml:12:"), std::string::npos) << m;
  EXPECT_NE(m.find("robustness.strategies[0].set.plant.effects.impact_sensor: plant.effects.impact_sensor: a noisy "
                   "impact sensor needs plant.sensor.impact_sensor: true"),
            std::string::npos) << m;
  EXPECT_EQ(l.errors.size(), 2u) << m;  // each once, though the strategy's is in both of its cells
}

TEST(RobustnessPlanErrors, APlanWithoutCellsIsRefused) {
  for (const std::string& section : {std::string("robustness:\n  baseline: false\n  strategies:\n"
                                                 "    - {label: im, strategy: {id: nelder_mead}}\n"),
                                     std::string("robustness:\n  devices: 3\n"),
                                     std::string("robustness:\n  strategies: []\n")}) {
    const Loaded l = plan_of(kBase + section);
    ASSERT_EQ(l.errors.size(), 1u) << section << l.message();
    EXPECT_EQ(l.errors[0].key, "robustness");
    EXPECT_EQ(l.errors[0].line, 4) << section;
    EXPECT_NE(l.errors[0].message.find("the plan has no cells"), std::string::npos) << l.errors[0].message;
  }
  const Loaded none = plan_of(kBase);
  ASSERT_EQ(none.errors.size(), 1u);
  EXPECT_NE(none.errors[0].message.find("no robustness section"), std::string::npos);
}

TEST(RobustnessPlanErrors, TheSectionsOwnMistakes) {
  struct Case {
    std::string section, needle;
  };
  const std::vector<Case> cases{
      {"robustness:\n  devics: 3\n", "robustness.devics: unknown key; did you mean 'devices'?"},
      {"robustness:\n  effects:\n    - {name: Eddy, key: plant.effects.eddy.epsilon, values: [0.1]}\n",
       "robustness.effects[0].name: 'Eddy' must be"},
      {"robustness:\n  effects:\n    - {name: eddy, key: plant.effects.eddy.epsilon, values: []}\n",
       "robustness.effects[0].values: must list at least one magnitude"},
      {"robustness:\n  effects:\n    - {name: eddy, key: plant.effects.eddy.epsilon}\n", "missing key 'values'"},
      {"robustness:\n  effects:\n    - {name: eddy, key: montecarlo.devices, values: [3]}\n",
       "'montecarlo' is composed by the sweep"},
      {"robustness:\n  bundles:\n    - {name: b, set: {strategy: {id: ceres}}}\n",
       "a cell's strategy is its variant's"},
      {"robustness:\n  strategies:\n    - {label: im, strategy: {id: nelder_mead}, operations: 30, read: [40]}\n",
       "operation 40 is beyond this strategy's K = 30"},
      {"robustness:\n  strategies:\n    - {label: im, strategy: {id: nelder_mead}, read: [30, 20]}\n",
       "must be >= 1 and increasing, got 20"},
      {"robustness:\n  strategies:\n    - {label: im, strategy: {id: nelder_mead}}\n"
       "    - {label: im, strategy: {id: r2r_dm}}\n",
       "the label 'im' is given twice"},
      {"robustness:\n  strategies:\n    - {label: im, strategy: {id: nelder_mead}}\n"
       "  comparisons:\n    - {im: im, dm: dm}\n",
       "'dm' is not a label of robustness.strategies (im)"},
      {"robustness:\n  soft_landing: 2\n", "robustness.soft_landing: must be in (0, 1)"},
      {"robustness:\n  devices: 4\n  strategies:\n    - {label: im, strategy: {id: nelder_mead}, devices: 5}\n",
       "robustness.strategies[0].devices: must be in [1, 4]"},
  };
  for (const Case& c : cases) {
    const Loaded l = plan_of(kBase + c.section);
    EXPECT_NE(l.message().find(c.needle), std::string::npos) << c.section << "gave:\n" << l.message();
    EXPECT_NE(l.message().find("sweep.yaml:"), std::string::npos) << l.message();
  }
  const Loaded list = plan_of(kBase + "strategies:\n  - {id: nelder_mead}\n" +
                              "robustness:\n  strategies:\n    - {label: im, strategy: {id: nelder_mead}}\n");
  EXPECT_NE(list.message().find("sweep.yaml:4:1: strategies: a robustness sweep runs the variants"), std::string::npos)
      << list.message();
}

// J_noise = N_s (σ² + Δ²/12) / f_s (§11) against J of the noise alone: the same operation played on the same
// device with and without the sensor's noise and ADC, Σ (i_noisy − i_clean)² / f_s averaged over operations
// (each its own noise stream). Relative spread of one operation's J: sqrt(2/N_s) = 5 %; over 200 operations
// 0.35 %, so 2 % is a 5σ bound.
double direct_noise_J(const Config& noisy, int operations) {
  Config clean = noisy;
  clean.plant.sensor.current_sigma = 0.0;
  clean.plant.sensor.adc = false;
  const Rho rho = Rho::nominal();
  SimulatedRelay a(rho, noisy.timeline, noisy.pull_in, noisy.plant);
  SimulatedRelay b(rho, clean.timeline, clean.pull_in, clean.plant);
  const int n = noisy.timeline.samples();
  std::vector<double> u(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) u[static_cast<std::size_t>(k)] = k < n / 2 ? 12.0 : 6.0;  // a pull-in, then a hold
  Capture ca, cb;
  double sum = 0.0;
  for (int op = 1; op <= operations; ++op) {
    EXPECT_TRUE(a.execute(u, op, &ca).ok);
    EXPECT_TRUE(b.execute(u, op, &cb).ok);
    double J = 0.0;
    for (int k = 0; k < n; ++k) {
      const double e = ca.i[static_cast<std::size_t>(k)] - cb.i[static_cast<std::size_t>(k)];
      J += e * e / noisy.timeline.f_s;
    }
    sum += J;
  }
  return sum / operations;
}

TEST(NoiseFloor, IsTheFormulaOfTheCaseStudy) {
  Config c;
  EXPECT_EQ(noise_floor_J(c), 0.0);
  c.plant.sensor.current_sigma = 1e-3;
  EXPECT_DOUBLE_EQ(noise_floor_J(c), 800 * 1e-6 / 1e5);  // σ² N_s / f_s
  c.plant.sensor.adc = true;
  const double lsb = 2.0 / 4096.0;  // 12 bits over ±1 A
  EXPECT_DOUBLE_EQ(noise_floor_J(c), 800 * (1e-6 + lsb * lsb / 12.0) / 1e5);
}

TEST(NoiseFloor, AgreesWithTheNoiseOfTheSimulatedSensor) {
  Config c;
  c.plant.sensor.current_sigma = 1e-3;
  c.plant.noise_seed = 1;
  const double white = direct_noise_J(c, 200);
  EXPECT_NEAR(white / noise_floor_J(c), 1.0, 0.02) << white << " vs " << noise_floor_J(c);
  // With the 12-bit ADC the quantisation adds Δ²/12 (the noise dithers it: σ = 2 LSB).
  c.plant.sensor.adc = true;
  const double quantised = direct_noise_J(c, 200);
  EXPECT_NEAR(quantised / noise_floor_J(c), 1.0, 0.02) << quantised << " vs " << noise_floor_J(c);
  EXPECT_GT(quantised / white, 1.01);  // the Δ²/12 term is there (it is 2 % of σ² here)
}

}  // namespace
}  // namespace r2r
