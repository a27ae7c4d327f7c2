// r2r-sim run as a process: the files it writes (operations.csv header and rows, summary.json, convergence.png),
// and bad inputs refused with exit 2 and nothing written.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim_process.hpp"

namespace r2r {
namespace {

using test::ToolRun;
namespace fs = std::filesystem;

const std::string kConfig = std::string(R2R_SOURCE_DIR) + "/configs/nominal.yaml";

class RunCommand : public test::SimProcess {};

std::vector<std::string> expected_header(const std::vector<int>& adapted) {
  std::vector<std::string> h = {"k",       "J",       "v_c",     "v_c_first", "t_c_error", "t_near_error",
                                "nrmse_z", "closed_in_window", "failure", "fallback", "R_hat"};
  for (int j : adapted) h.push_back("theta_over_nom_" + std::to_string(j));
  for (int j : adapted) h.push_back("theta_over_true_" + std::to_string(j));
  return h;
}

TEST_F(RunCommand, WritesOneRowPerOperationAndTheFigure) {
  const fs::path out = tmp_ / "out";
  const ToolRun r = run({"run", "--config", kConfig, "--strategy", "nelder_mead", "--seed", "1", "--device-index", "2",
                         "--mapping", "stops", "--operations", "25", "--out", out.string(), "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> lines = test::split(test::read_text(out / "operations.csv"), '\n');
  ASSERT_EQ(lines.size(), 27u);  // header, 25 rows, the empty string after the last newline
  EXPECT_EQ(test::split(lines[0], ','), expected_header({1, 2, 3, 4, 5, 6, 8, 9}));
  for (std::size_t k = 1; k <= 25; ++k) {
    const std::vector<std::string> f = test::split(lines[k], ',');
    ASSERT_EQ(f.size(), 27u) << lines[k];
    EXPECT_EQ(f[0], std::to_string(k));
    EXPECT_FALSE(f[1].empty()) << "J of operation " << k;
    EXPECT_FALSE(f[6].empty()) << "NRMSE_z of operation " << k;
  }
  // Operation 1 asks θ_nom (§7): every θ̂_j/θ_nom,j is 1.
  const std::vector<std::string> first = test::split(lines[1], ',');
  for (std::size_t c = 11; c < 19; ++c) EXPECT_EQ(first[c], "1") << "column " << c;
  EXPECT_TRUE(lines.back().empty());

  const nlohmann::json s = nlohmann::json::parse(test::read_text(out / "summary.json"));
  EXPECT_EQ(s.at("strategy").at("id"), "nelder_mead");
  EXPECT_EQ(s.at("operations"), 25);
  EXPECT_EQ(s.at("mapping"), "stops");
  EXPECT_GE(s.at("strategy_seconds").at("mean").get<double>(), 0.0);
  // The verdicts after operation K: within the warm-up nothing is raised; the consistency verdict is off.
  EXPECT_EQ(s.at("adequacy").at("model_inadequate"), false);
  EXPECT_TRUE(s.at("adequacy").at("theta_inconsistent").is_null());
  if (test::gnuplot_on_path())
    EXPECT_TRUE(test::is_png(out / "convergence.png"));
  else
    EXPECT_FALSE(fs::exists(out / "convergence.png"));
  for (const std::string& e : entries(out)) EXPECT_NE(e.front(), '.') << "temporary left behind: " << e;
}

TEST_F(RunCommand, TheConsistencyVerdictIsInTheSummaryWhereItRuns) {
  const fs::path config = tmp_ / "consistency.yaml";
  testing::write_text(config, test::read_text(kConfig) + "\nadequacy: {consistency: true, warmup: 5, window: 5}\n");
  const fs::path out = tmp_ / "out";
  const ToolRun r = run({"run", "--config", config.string(), "--strategy", "nelder_mead", "--mapping", "stops",
                         "--operations", "12", "--out", out.string(), "--no-plot", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json s = nlohmann::json::parse(test::read_text(out / "summary.json"));
  const nlohmann::json& ti = s.at("adequacy").at("theta_inconsistent");
  ASSERT_TRUE(ti.is_object()) << s.dump();
  EXPECT_EQ(ti.at("active"), false) << ti.dump();
  EXPECT_TRUE(ti.at("deviation").at("5").is_number()) << ti.dump();
  EXPECT_TRUE(ti.at("deviation").at("10").is_null()) << ti.dump();  // θ10 not adapted under §3's model
}

TEST_F(RunCommand, PaperMappingHasSixThetaColumnsEach) {
  const fs::path out = tmp_ / "out";
  const ToolRun r = run({"run", "--config", kConfig, "--strategy", "subspace", "--mapping", "paper", "--operations",
                         "3", "--out", out.string(), "--no-plot", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> lines = test::split(test::read_text(out / "operations.csv"), '\n');
  EXPECT_EQ(test::split(lines[0], ','), expected_header({1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(lines.size(), 5u);
  EXPECT_FALSE(fs::exists(out / "convergence.png"));
}

TEST_F(RunCommand, R2rDmIsAChangeOfStrategy) {
  const fs::path out = tmp_ / "out";
  const ToolRun r = run({"run", "--config", kConfig, "--strategy", "r2r_dm", "--options", "{impact: first}",
                         "--operations", "4", "--out", out.string(), "--no-plot", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json s = nlohmann::json::parse(test::read_text(out / "summary.json"));
  EXPECT_EQ(s.at("strategy").at("id"), "r2r_dm");
  EXPECT_EQ(s.at("strategy").at("options"), "{impact: first}");
}

TEST_F(RunCommand, ProgressLineOnStderr) {
  const ToolRun r = run({"run", "--config", kConfig, "--operations", "5", "--out", (tmp_ / "out").string(),
                         "--no-plot"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("run: operation 5/5"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("NRMSE_z"), std::string::npos) << r.err;
}

TEST_F(RunCommand, BadInputsExitTwoAndWriteNothing) {
  const fs::path out = tmp_ / "out";
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"--strategy", "no_such_strategy", "--operations", "3"}, "no_such_strategy"},
      {{"--strategy", "ceres", "--options", "{windw: 3}", "--operations", "3"}, "unknown option 'windw'"},
      {{"--options", "[1, 2]", "--operations", "3"}, "options"},
      {{"--operations", "0"}, "--operations"},
      {{"--operations", "12x"}, "--operations"},
      {{"--mapping", "sideways", "--operations", "3"}, "--mapping"},
      {{"--seed", "1", "--operations", "3"}, "device-index"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"run", "--config", kConfig, "--out", out.string(), "--quiet"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const ToolRun r = run(args);
    EXPECT_EQ(r.exit_code, 2) << c.says << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.says << ": the output directory was created";
  }
  const ToolRun missing = run({"run", "--config", (tmp_ / "none.yaml").string(), "--operations", "2", "--out",
                               out.string()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(RunCommand, HelpDocumentsTheFiles) {
  const ToolRun r = run({"run", "--help"});
  ASSERT_EQ(r.exit_code, 0);
  for (const char* s : {"operations.csv", "convergence.png", "summary.json", "theta_over_true_", "--strategy",
                        "--mapping", "--options", "R2R_PLUGIN_PATH"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
}

}  // namespace
}  // namespace r2r
