// The montecarlo section of a config: defaults, errors with the config file's own lines, labels, and the
// documentation of its keys in docs/config.md.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/config/config.hpp"
#include "r2r/experiment/montecarlo_settings.hpp"

namespace r2r {
namespace {

Config load(const std::string& yaml) {
  ConfigLoad l = load_config_string(yaml, "mc.yaml");
  EXPECT_TRUE(l.ok()) << l.message();
  return l.config;
}

std::string joined(const std::vector<ConfigError>& errors) {
  std::string s;
  for (const ConfigError& e : errors) s += e.str() + "\n";
  return s;
}

TEST(MonteCarloSettings, AbsentSectionGivesTheCaseStudyDefaults) {
  MonteCarloSettings s;
  s.devices = 3;  // must be overwritten
  EXPECT_TRUE(read_montecarlo_settings(load("mapping: paper\n"), &s).empty());
  EXPECT_EQ(s.devices, 10000u);
  EXPECT_EQ(s.operations, 600);
  EXPECT_EQ(s.seed, montecarlo_defaults::kSeed);
  EXPECT_EQ(s.chunk_devices, montecarlo_defaults::kChunkDevices);
  EXPECT_EQ(s.threads, 0);
}

TEST(MonteCarloSettings, ReadsEveryKey) {
  const Config c = load("mapping: paper\nstrategies:\n  - {id: nelder_mead}\n  - {id: r2r_dm}\n"
                        "montecarlo:\n  devices: 20\n  operations: 50\n  seed: 0x2a\n  chunk_devices: 7\n"
                        "  threads: 3\n  labels: [im, dm]\n");
  MonteCarloSettings s;
  ASSERT_TRUE(read_montecarlo_settings(c, &s).empty());
  EXPECT_EQ(s.devices, 20u);
  EXPECT_EQ(s.operations, 50);
  EXPECT_EQ(s.seed, 42u);
  EXPECT_EQ(s.chunk_devices, 7u);
  EXPECT_EQ(s.threads, 3);
  EXPECT_EQ(s.labels, (std::vector<std::string>{"im", "dm"}));
  std::string error;
  const auto st = experiment_strategies(c, s, &error);
  ASSERT_EQ(st.size(), 2u) << error;
  EXPECT_EQ(st[0].label, "im");
  EXPECT_EQ(st[1].spec.id, "r2r_dm");
}

TEST(MonteCarloSettings, ErrorsNameTheFileLineAndKey) {
  const Config c = load("mapping: paper\nmontecarlo:\n  devics: 20\n  operations: 0\n  seed: -1\n"
                        "  labels: [Bad Label]\n");
  MonteCarloSettings s;
  const std::vector<ConfigError> errors = read_montecarlo_settings(c, &s);
  const std::string text = joined(errors);
  EXPECT_NE(text.find("mc.yaml:3:3: montecarlo.devics: unknown key; did you mean 'devices'?"), std::string::npos)
      << text;
  EXPECT_NE(text.find("mc.yaml:4:3: montecarlo.operations: must be at least 1"), std::string::npos) << text;
  EXPECT_NE(text.find("montecarlo.seed"), std::string::npos) << text;
  EXPECT_NE(text.find("montecarlo.labels[0]"), std::string::npos) << text;
  EXPECT_EQ(s.devices, 10000u) << "a failed read leaves the settings alone";
}

TEST(MonteCarloSettings, DefaultStrategiesAndLabels) {
  MonteCarloSettings s;
  std::string error;
  const auto d = experiment_strategies(load("mapping: paper\n"), s, &error);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].label, "r2r_im");
  EXPECT_EQ(d[0].spec.id, "nelder_mead");
  EXPECT_EQ(d[1].label, "r2r_dm");

  const auto three = experiment_strategies(
      load("strategies:\n  - {id: nelder_mead}\n  - {id: r2r_dm}\n  - {id: r2r_dm, options: {impact: first}}\n"
           "  - {id: r2r_dm, options: {impact: max}}\n  - {id: nlopt}\n"),
      s, &error);
  ASSERT_EQ(three.size(), 5u) << error;
  EXPECT_EQ(three[2].label, "r2r_dm_first");
  EXPECT_EQ(three[3].label, "r2r_dm_2") << "a repeated label is made unique";
  EXPECT_EQ(three[4].label, "nlopt");

  s.labels = {"only_one"};
  EXPECT_TRUE(experiment_strategies(load("mapping: paper\n"), s, &error).empty());
  EXPECT_NE(error.find("1 labels for 2 strategies"), std::string::npos) << error;
}

// docs/config.md documents the section in its own table ("| name | ..." rows without backticks, so that the core
// schema check does not see them): exactly montecarlo_keys().
TEST(MonteCarloSettings, DocumentedInConfigMd) {
  std::ifstream in(std::string(R2R_SOURCE_DIR) + "/docs/config.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  const auto start = doc.find("### montecarlo");
  ASSERT_NE(start, std::string::npos) << "docs/config.md has no '### montecarlo' section";
  const auto end = doc.find("\n#", start + 1);
  std::istringstream section(doc.substr(start, end - start));
  std::vector<std::string> documented;
  for (std::string line; std::getline(section, line);) {
    if (line.rfind("| montecarlo.", 0) != 0) continue;
    const auto bar = line.find('|', 2);
    std::string key = line.substr(2, bar - 2);
    key.erase(key.find_last_not_of(' ') + 1);
    documented.push_back(key.substr(std::string("montecarlo.").size()));
  }
  EXPECT_EQ(documented, montecarlo_keys());
}

}  // namespace
}  // namespace r2r
