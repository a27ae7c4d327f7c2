// r2r-sim robustness as a real process on a small plan: each cell is an ordinary Monte Carlo (the same bytes as
// `r2r-sim montecarlo` of the cell's config), the same results after an interrupt and a resume, from shards and
// merge, for any thread count and lanes; bad input refused before anything is written.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/tool_process.hpp"

namespace fs = std::filesystem;

namespace {

using r2r::testing::gnuplot_on_path;
using r2r::testing::read_text;
using r2r::testing::ToolRun;
using r2r::testing::write_text;

// 6 devices in chunks of 4 (so a shard 0/2 cell has chunks of 2 and 1 devices), 3 plants x 2 strategies.
const char* kSweep =
    "mapping: stops\n"
    "robustness:\n"
    "  devices: 6\n"
    "  operations: 24\n"
    "  seed: 1\n"
    "  chunk_devices: 4\n"
    "  effects:\n"
    "    - {name: eddy, axis: \"epsilon [1]\", key: plant.effects.eddy.epsilon, values: [0.05]}\n"
    "  bundles:\n"
    "    - {name: realistic, set: {plant: {effects: {preset: realistic}}}}\n"
    "  strategies:\n"
    "    - {label: nelder_mead, strategy: {id: nelder_mead}, read: [10, 24]}\n"
    "    - {label: r2r_dm, strategy: {id: r2r_dm}, set: {plant: {effects: {impact_sensor: {sigma_r: 0, sigma_f: 0}}}}}\n"
    "  comparisons:\n"
    "    - {im: nelder_mead, dm: r2r_dm}\n";

const std::vector<std::string> kCells{"baseline/nelder_mead", "baseline/r2r_dm",  "eddy-0.05/nelder_mead",
                                      "eddy-0.05/r2r_dm",     "realistic/nelder_mead", "realistic/r2r_dm"};

// The files whose bytes must not depend on how the sweep was run.
std::vector<std::string> result_files() {
  std::vector<std::string> f{"cells.csv", "summary.json", "report.md", "effects/eddy/nelder_mead-k10.csv",
                             "effects/eddy/nelder_mead-k24.csv", "effects/eddy/r2r_dm-k24.csv", "bundles/realistic.csv"};
  for (const std::string& c : kCells) f.push_back("cells/" + c + "/percentiles.csv");
  return f;
}

class RobustnessCli : public r2r::testing::ToolTest {
 protected:
  void SetUp() override {
    ToolTest::SetUp();
    config_ = (tmp_ / "sweep.yaml").string();
    write_text(config_, kSweep);
  }
  ToolRun run(const std::vector<std::string>& args) { return run_exe(R2R_SIM_EXE, args); }
  ToolRun sweep(const std::string& dir, std::vector<std::string> extra = {}, const std::string& config = "") {
    std::vector<std::string> args{"robustness", "--config", config.empty() ? config_ : config, "--out",
                                  (tmp_ / dir).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return run(args);
  }
  void expect_same_results(const std::string& a, const std::string& b) {
    for (const std::string& f : result_files()) {
      const std::string x = read_text(tmp_ / a / f), y = read_text(tmp_ / b / f);
      EXPECT_FALSE(x.empty()) << a << "/" << f;
      EXPECT_TRUE(x == y) << f << " differs between " << a << " and " << b;
    }
  }
  std::string config_;
};

TEST_F(RobustnessCli, EachCellIsTheMonteCarloOfItsOwnConfig) {
  const ToolRun r = sweep("s", {"--threads", "1", "--no-plot"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("6 cells (3 plants x 2 strategies)"), std::string::npos) << r.out;
  // The cell's Monte Carlo directory holds the config it ran: run by montecarlo, it gives the same records.
  const nlohmann::json m = nlohmann::json::parse(read_text(tmp_ / "s" / "cells" / "eddy-0.05" / "r2r_dm" / "manifest.json"));
  EXPECT_TRUE(m.at("complete").get<bool>());
  write_text(tmp_ / "cell.yaml", m.at("config_text").get<std::string>());
  const ToolRun mc = run({"montecarlo", "--config", (tmp_ / "cell.yaml").string(), "--out", (tmp_ / "mc").string(),
                          "--threads", "2", "--no-plot"});
  ASSERT_EQ(mc.exit_code, 0) << mc.err;
  const std::string cell = read_text(tmp_ / "s" / "cells" / "eddy-0.05" / "r2r_dm" / "percentiles.csv");
  EXPECT_FALSE(cell.empty());
  EXPECT_TRUE(cell == read_text(tmp_ / "mc" / "r2r_dm" / "percentiles.csv"));
  // The effect acts: the eddy plant is another plant than the baseline.
  EXPECT_NE(cell, read_text(tmp_ / "s" / "cells" / "baseline" / "r2r_dm" / "percentiles.csv"));
  // One row per cell and read (nelder_mead at 10 and 24, r2r_dm at 24), the plant beside every number.
  const std::string csv = read_text(tmp_ / "s" / "cells.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 3 * 3);
  EXPECT_NE(csv.find("eddy-0.05/r2r_dm,eddy-0.05,effect,eddy,0.05,r2r_dm,r2r_dm,24,6,\"eddy(epsilon=0.05)\",stops,1,"),
            std::string::npos) << csv;
  EXPECT_NE(csv.find("baseline/nelder_mead,baseline,baseline,,,nelder_mead,nelder_mead,10,6,\"none\",stops,1,"),
            std::string::npos) << csv;
  // J_noise of the realistic bundle: 1 mA + 12-bit ADC over ±1 A, 800 samples at 100 kHz.
  const nlohmann::json s = nlohmann::json::parse(read_text(tmp_ / "s" / "summary.json"));
  const double lsb = 2.0 / 4096.0;
  bool found = false;
  for (const auto& c : s.at("cells"))
    if (c.at("name") == "realistic/nelder_mead") {
      found = true;
      EXPECT_NEAR(c.at("J_noise").get<double>(), 800 * (1e-6 + lsb * lsb / 12) / 1e5, 1e-20);
      EXPECT_NE(c.at("plant").get<std::string>().find("eddy(epsilon=0.03)"), std::string::npos);
      EXPECT_EQ(c.at("devices"), 6);
      EXPECT_EQ(c.at("mapping"), "stops");
    }
  EXPECT_TRUE(found);
  const std::string report = read_text(tmp_ / "s" / "report.md");
  EXPECT_NE(report.find("## Effect: eddy"), std::string::npos);
  EXPECT_NE(report.find("## Bundle: realistic"), std::string::npos);
  EXPECT_NE(report.find("nelder_mead (k = 24) against r2r_dm (k = 24)"), std::string::npos);
}

TEST_F(RobustnessCli, InterruptResumeThreadsAndShardsGiveTheSameBytes) {
  ASSERT_EQ(sweep("full", {"--threads", "1", "--no-plot"}).exit_code, 0);
  // Stopped after 10 work units: cell 0 (6 units) done, cell 1 with its first chunk (4 devices) written.
  const ToolRun stopped = sweep("part", {"--threads", "1", "--no-plot", "--stop-after-devices", "10"});
  EXPECT_EQ(stopped.exit_code, 5) << stopped.err;
  EXPECT_NE(stopped.err.find("--resume"), std::string::npos) << stopped.err;
  EXPECT_FALSE(fs::exists(tmp_ / "part" / "report.md"));
  EXPECT_FALSE(nlohmann::json::parse(read_text(tmp_ / "part" / "manifest.json")).at("complete").get<bool>());
  const ToolRun again = sweep("part", {"--no-plot"});
  EXPECT_EQ(again.exit_code, 2) << again.err;  // the earlier records are not overwritten silently
  const ToolRun resumed = sweep("part", {"--threads", "2", "--no-plot", "--resume"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.out.find("cell 2/6 baseline/r2r_dm: 2 units run, 4 resumed"), std::string::npos) << resumed.out;
  expect_same_results("full", "part");
  // The plants of a chunk in lock-step (the default) or one at a time: the same bytes.
  ASSERT_EQ(sweep("alone", {"--threads", "1", "--no-plot", "--lanes", "1"}).exit_code, 0);
  expect_same_results("full", "alone");

  // Shards: 0/2 and 1/2, then merge; an incomplete shard and a missing one are refused.
  const ToolRun s0 = sweep("sh0", {"--no-plot", "--shard", "0/2"});
  ASSERT_EQ(s0.exit_code, 0) << s0.err;
  EXPECT_FALSE(fs::exists(tmp_ / "sh0" / "cells.csv"));
  const ToolRun s1 = sweep("sh1", {"--no-plot", "--shard", "1/2", "--stop-after-devices", "4"});
  ASSERT_EQ(s1.exit_code, 5) << s1.err;
  const ToolRun early = run({"merge", "--out", (tmp_ / "early").string(), "--no-plot", (tmp_ / "sh0").string(),
                             (tmp_ / "sh1").string()});
  EXPECT_EQ(early.exit_code, 5) << early.err;
  EXPECT_NE(early.err.find("(shard 1/2): not complete"), std::string::npos) << early.err;
  EXPECT_FALSE(fs::exists(tmp_ / "early"));
  ASSERT_EQ(sweep("sh1", {"--no-plot", "--shard", "1/2", "--resume"}).exit_code, 0);
  const ToolRun alone = run({"merge", "--out", (tmp_ / "alone").string(), "--no-plot", (tmp_ / "sh0").string()});
  EXPECT_EQ(alone.exit_code, 2) << alone.err;
  EXPECT_NE(alone.err.find("a shard directory not given?"), std::string::npos) << alone.err;
  const ToolRun merged = run({"merge", "--out", (tmp_ / "merged").string(), "--no-plot", (tmp_ / "sh0").string(),
                              (tmp_ / "sh1").string()});
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  expect_same_results("full", "merged");
}

TEST_F(RobustnessCli, FiguresOfEveryEffectAndBundle) {
  if (!gnuplot_on_path()) GTEST_SKIP() << "gnuplot not installed";
  ASSERT_EQ(sweep("f").exit_code, 0);
  for (const char* fig : {"effect_eddy", "bundle_realistic"}) {
    EXPECT_TRUE(r2r::testing::is_png(tmp_ / "f" / "figures" / (std::string(fig) + ".png"))) << fig;
    EXPECT_NE(read_text(tmp_ / "f" / "figures" / (std::string(fig) + ".svg")).find("<svg"), std::string::npos) << fig;
  }
  EXPECT_NE(read_text(tmp_ / "f" / "report.md").find("![eddy](figures/effect_eddy.png)"), std::string::npos);
}

TEST_F(RobustnessCli, BadInputIsRefusedBeforeAnythingIsWritten) {
  struct Case {
    std::string yaml, needle;
  };
  const std::string base = "mapping: stops\nrobustness:\n  devices: 2\n  operations: 3\n";
  const std::vector<Case> cases{
      // A magnitude out of range: file:line:column, the sweep's key, the config key, the value, the range.
      {base + "  effects:\n    - name: gap\n      key: plant.effects.gap.kappa\n      values: [0.1, 2]\n"
              "  strategies:\n    - {label: im, strategy: {id: nelder_mead}}\n",
       "sweep.yaml:8:21: robustness.effects[0].values[1]: plant.effects.gap.kappa: must be in [0, 1], got 2"},
      // A plan without cells.
      {base + "  strategies: []\n", "sweep.yaml:2:1: robustness: the plan has no cells"},
      // A strategy no plugin provides: named with its cell.
      {base + "  strategies:\n    - {label: x, strategy: {id: no_such_strategy}}\n", "cell baseline/x"},
  };
  for (const Case& c : cases) {
    write_text(config_, c.yaml);
    const ToolRun r = sweep("never");
    EXPECT_EQ(r.exit_code, 2) << c.yaml << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.yaml << "gave: " << r.err;
    EXPECT_FALSE(fs::exists(tmp_ / "never")) << c.yaml;
  }
}

TEST_F(RobustnessCli, ListPrintsThePlanAndRunsNothing) {
  const ToolRun r = run({"robustness", "--config", config_, "--list"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const std::string& c : kCells) EXPECT_NE(r.out.find(c), std::string::npos) << c << " in " << r.out;
  EXPECT_NE(r.out.find("eddy(epsilon=0.05)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("6 cells (3 plants x 2 strategies), N = 6, S = 1, 864 operations in all"), std::string::npos)
      << r.out;
}

}  // namespace
