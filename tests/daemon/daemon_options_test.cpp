// The daemon section of the config (daemon/src/daemon_options.hpp): defaults, unknown keys with file:line,
// ranges, and docs/daemon.md documenting every key.
#include <gtest/gtest.h>

#include "daemon_options.hpp"
#include "daemon_test_support.hpp"

using namespace r2r::daemon;

TEST(DaemonOptions, AbsentSectionGivesDefaults) {
  const r2r::ConfigLoad c = r2r::load_config_string("mapping: stops\n", "x.yaml");
  ASSERT_TRUE(c.ok()) << c.message();
  const DaemonOptionsLoad d = load_daemon_options(c.config);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d.options.plant, PlantKind::sim);
  EXPECT_EQ(d.options.max_consecutive_failures, 50);
}

TEST(DaemonOptions, ShippedConfigsParse) {
  for (const char* f : {"configs/r2rd.yaml", "configs/r2rd-dm.yaml"}) {
    const r2r::ConfigLoad c = r2r::load_config_file(r2r::daemon_test::source(f).string());
    ASSERT_TRUE(c.ok()) << c.message();
    const DaemonOptionsLoad d = load_daemon_options(c.config);
    EXPECT_TRUE(d.ok()) << (d.errors.empty() ? "" : d.errors[0].str());
  }
}

TEST(DaemonOptions, UnknownKeysAndBadValuesNameFileAndLine) {
  const std::string yaml =
      "strategy: {id: nelder_mead}\n"
      "daemon:\n"
      "  plant: sim\n"
      "  sim:\n"
      "    rat: 5\n"
      "    trigger: sometimes\n"
      "  safety:\n"
      "    max_consecutive_failures: 0\n";
  const r2r::ConfigLoad c = r2r::load_config_string(yaml, "r2rd.yaml");
  ASSERT_TRUE(c.ok()) << c.message();
  const DaemonOptionsLoad d = load_daemon_options(c.config);
  ASSERT_EQ(d.errors.size(), 3u);
  std::string all;
  for (const auto& e : d.errors) all += e.str() + "\n";
  EXPECT_NE(all.find("r2rd.yaml:5:5: daemon.sim.rat: unknown key; did you mean 'rate'?"), std::string::npos) << all;
  EXPECT_NE(all.find("r2rd.yaml:6:14: daemon.sim.trigger: expected one of periodic, manual, continuous"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("r2rd.yaml:8:5: daemon.safety.max_consecutive_failures: must be at least 1"), std::string::npos)
      << all;
}

TEST(DaemonOptions, EveryKeyIsDocumented) {
  const std::string doc = r2r::daemon_test::read_text(r2r::daemon_test::source("docs/daemon.md"));
  for (const auto& k : daemon_keys()) EXPECT_NE(doc.find("`" + k + "`"), std::string::npos) << k;
}
