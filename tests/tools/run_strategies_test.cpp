// `r2r-sim run --strategy a,b`: several strategies on the same device with the same noise, each exactly as it
// runs alone, drawn on the same axes; and the progress line's time left.
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/tool_process.hpp"

namespace fs = std::filesystem;

namespace {

using r2r::testing::read_text;
using r2r::testing::ToolRun;

class RunStrategies : public r2r::testing::ToolTest {
 protected:
  ToolRun sim(std::vector<std::string> args) {
    args.insert(args.begin(), {"run", "--config", R2R_SOURCE_DIR "/configs/nominal.yaml", "--seed", "1",
                               "--device-index", "2", "--operations", "25"});
    return run_exe(R2R_SIM_EXE, args);
  }
};

TEST_F(RunStrategies, EachAsItRunsAloneOnTheSameAxes) {
  const ToolRun both = sim({"--strategy", "nelder_mead,r2r_dm", "--out", (tmp_ / "both").string()});
  ASSERT_EQ(both.exit_code, 0) << both.err;
  for (const char* id : {"nelder_mead", "r2r_dm"}) {
    const ToolRun alone = sim({"--strategy", id, "--out", (tmp_ / id).string(), "--no-plot", "--quiet"});
    ASSERT_EQ(alone.exit_code, 0) << alone.err;
    const std::string a = read_text(tmp_ / id / "operations.csv");
    EXPECT_FALSE(a.empty());
    EXPECT_TRUE(a == read_text(tmp_ / "both" / id / "operations.csv")) << id << " differs from its run alone";
    // The saved state after operation K: the strategy's own, the same alone and side by side.
    const std::string state = read_text(tmp_ / id / "strategy_state");
    EXPECT_EQ(state.rfind(std::string("r2r-strategy-state ") + id + " ", 0), 0u) << state.substr(0, 80);
    EXPECT_TRUE(state == read_text(tmp_ / "both" / id / "strategy_state")) << id;
    const nlohmann::json s = nlohmann::json::parse(read_text(tmp_ / "both" / id / "summary.json"));
    EXPECT_EQ(s.at("strategy").at("id"), id);
    EXPECT_FALSE(fs::exists(tmp_ / "both" / id / "convergence.png"));
  }
  const nlohmann::json s = nlohmann::json::parse(read_text(tmp_ / "both" / "summary.json"));
  ASSERT_EQ(s.at("strategies").size(), 2u);
  EXPECT_EQ(s.at("strategies")[0].at("id"), "nelder_mead");
  EXPECT_EQ(s.at("strategies")[1].at("dir"), "r2r_dm");
  if (r2r::testing::gnuplot_on_path()) {
    EXPECT_TRUE(r2r::testing::is_png(tmp_ / "both" / "convergence.png"));
  }
  // One progress line per strategy, each ending with the time it took.
  EXPECT_NE(both.err.find("run nelder_mead: operation 25/25 (100 %)"), std::string::npos) << both.err;
  EXPECT_NE(both.err.find("run r2r_dm: operation 25/25 (100 %)"), std::string::npos) << both.err;
  EXPECT_NE(both.err.find(" in "), std::string::npos) << both.err;
}

TEST_F(RunStrategies, BadListsAreRefusedBeforeAnyWork) {
  const ToolRun twice = sim({"--strategy", "nelder_mead,nelder_mead", "--out", (tmp_ / "x").string()});
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_NE(twice.err.find("given twice"), std::string::npos) << twice.err;
  const ToolRun empty = sim({"--strategy", "nelder_mead,", "--out", (tmp_ / "x").string()});
  EXPECT_EQ(empty.exit_code, 2);
  const ToolRun options = sim({"--strategy", "nelder_mead,r2r_dm", "--options", "{tol_x: 1e-9}", "--out",
                               (tmp_ / "x").string()});
  EXPECT_EQ(options.exit_code, 2);
  EXPECT_NE(options.err.find("--options is for one strategy"), std::string::npos) << options.err;
  const ToolRun unknown = sim({"--strategy", "nelder_mead,no_such", "--out", (tmp_ / "x").string()});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_FALSE(fs::exists(tmp_ / "x"));
}

}  // namespace
