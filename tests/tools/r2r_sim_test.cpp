// r2r-sim operate / uncontrolled, run as a separate process in a temporary directory: exit codes, messages,
// the files written (and, on every error, that none are left behind).
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "r2r/control/flat_controller.hpp"
#include "r2r/model/device.hpp"
#include "r2r/model/theta.hpp"
#include "support/tool_process.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using r2r::testing::gnuplot_on_path;
using r2r::testing::read_text;
using r2r::testing::split;
using r2r::testing::ToolRun;
using r2r::testing::write_text;

std::string join_numbers(const std::vector<double>& v) {
  std::ostringstream s;
  s.precision(17);
  for (std::size_t j = 0; j < v.size(); ++j) s << (j ? "," : "") << v[j];
  return s.str();
}


class R2rSim : public r2r::testing::ToolTest {
 protected:
  // Runs r2r-sim with `args` (and an optional environment prefix such as "PATH=/x"), capturing both streams.
  ToolRun run(const std::vector<std::string>& args, const std::string& env = "") { return run_exe(R2R_SIM_EXE, args, env); }

  // configs/nominal.yaml when present; otherwise an all-defaults config (the defaults are the nominal case).
  std::string nominal_config() {
    const fs::path shipped = fs::path(R2R_SOURCE_DIR) / "configs" / "nominal.yaml";
    if (fs::exists(shipped)) return shipped.string();
    const fs::path p = tmp_ / "nominal.yaml";
    write_text(p, "# all defaults: the nominal device, mapping paper\n");
    return p.string();
  }
  std::string config_with(const std::string& name, const std::string& yaml) {
    const fs::path p = tmp_ / name;
    write_text(p, yaml);
    return p.string();
  }

  static json summary(const fs::path& dir) { return json::parse(read_text(dir / "summary.json")); }
  static double number(const json& j, const char* key) {
    return j.at(key).is_null() ? std::nan("") : j.at(key).get<double>();
  }
  // Names in `dir` (all of them, hidden temporaries included).
};

// The CSV as rows of fields (header excluded); checks the header.
std::vector<std::vector<std::string>> read_csv(const fs::path& p) {
  std::istringstream in(read_text(p));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t,u,i,i_pred,z,z_ref,v");
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) rows.push_back(split(line, ','));
  return rows;
}

bool is_png(const fs::path& p) {
  const std::string head = read_text(p).substr(0, 8);
  return head == std::string("\x89PNG\r\n\x1a\n", 8);
}

std::vector<double> nominal_theta_1_6() {
  const r2r::Theta th = r2r::theta_of(r2r::Rho::nominal());
  return {th(1), th(2), th(3), th(4), th(5), th(6)};
}

TEST_F(R2rSim, OperateNominalLandsSoftlyAndWritesEveryFile) {
  const fs::path out = tmp_ / "nominal";  // does not exist yet: created by the tool
  const ToolRun r = run({"operate", "--config", nominal_config(), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;

  const json s = summary(out);
  for (const char* key : {"J", "v_c", "v_c_first", "impacts", "t_c", "t_c_error", "t_near_error", "nrmse_z",
                          "closed_in_window", "failure", "bounces", "clipped_samples", "R_hat", "theta_hat", "device",
                          "mapping", "integrator"})
    EXPECT_TRUE(s.contains(key)) << key;
  EXPECT_LT(number(s, "J"), 1e-10);
  EXPECT_LT(number(s, "v_c"), 0.01);
  EXPECT_TRUE(s.at("closed_in_window").get<bool>());
  EXPECT_FALSE(s.at("failure").get<bool>());
  EXPECT_EQ(s.at("mapping"), "paper");
  EXPECT_EQ(s.at("integrator"), "fast");
  ASSERT_EQ(s.at("theta_hat").size(), 10u);  // θ1..θ10 (θ10 = 0: no eddy loop in the model)
  EXPECT_EQ(s.at("theta_hat")[9].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(s.at("theta_hat")[0].get<double>(), r2r::theta_of(r2r::Rho::nominal())(1));
  EXPECT_DOUBLE_EQ(s.at("theta_hat")[6].get<double>(), 50.0);  // θ̂7 = R̂ (noise-free power-up measurement)
  EXPECT_DOUBLE_EQ(s.at("device").at("m").get<double>(), 1.6e-3);

  const auto rows = read_csv(out / "operation.csv");
  ASSERT_EQ(rows.size(), 800u);
  for (const auto& row : rows) ASSERT_EQ(row.size(), 7u);
  EXPECT_EQ(std::stod(rows[0][0]), 0.0);
  EXPECT_DOUBLE_EQ(std::stod(rows[799][0]), 799e-5);
  EXPECT_DOUBLE_EQ(std::stod(rows[0][4]), 1e-3);      // z starts at the open stop
  EXPECT_NEAR(std::stod(rows[799][4]), 0.0, 1e-9);    // and ends closed
  EXPECT_DOUBLE_EQ(std::stod(rows[799][5]), 0.0);     // z_ref after t_ref is z_min

  if (gnuplot_on_path()) {
    EXPECT_TRUE(is_png(out / "operation.png"));
  } else {
    EXPECT_FALSE(fs::exists(out / "operation.png"));
  }
  for (const auto& name : entries(out)) EXPECT_NE(name[0], '.') << "temporary left behind: " << name;
}

// The CSV carries the profile at full precision: u and i_pred read back bit for bit.
TEST_F(R2rSim, OperateCsvHoldsTheProfileAtFullPrecision) {
  const fs::path out = tmp_ / "o";
  ASSERT_EQ(run({"operate", "--config", nominal_config(), "--out", out.string(), "--no-plot"}).exit_code, 0);
  const r2r::Timeline tl;
  const r2r::FlatController controller(tl, r2r::SupplyLimits{});
  r2r::Profile p;
  ASSERT_TRUE(controller.compute(r2r::theta_of(r2r::Rho::nominal()), &p).ok());
  const auto rows = read_csv(out / "operation.csv");
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(p.size()));
  for (std::size_t k = 0; k < rows.size(); ++k) {
    ASSERT_EQ(std::stod(rows[k][1]), p.u[k]) << "u at k = " << k;
    ASSERT_EQ(std::stod(rows[k][3]), p.y2_hat[k]) << "i_pred at k = " << k;
  }
  EXPECT_FALSE(fs::exists(out / "operation.png"));  // --no-plot
}

TEST_F(R2rSim, OperateWithoutGnuplotWarnsAndWritesTheRest) {
  const fs::path out = tmp_ / "noplot";
  const ToolRun r = run({"operate", "--config", nominal_config(), "--out", out.string()}, "PATH=/nonexistent");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("gnuplot-nox"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "operation.png"));
  EXPECT_TRUE(fs::exists(out / "operation.csv"));
  EXPECT_TRUE(fs::exists(out / "summary.json"));
}

TEST_F(R2rSim, OperateSeededDeviceUsesThatDeviceAndNominalThetaHat) {
  const fs::path out = tmp_ / "seeded";
  const ToolRun r = run({"operate", "--config", nominal_config(), "--seed", "7", "--device-index", "3", "--out",
                     out.string(), "--no-plot"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json s = summary(out);
  const r2r::Rho rho = r2r::device_rho(7, 3);
  EXPECT_EQ(s.at("device").at("m").get<double>(), rho.m);
  EXPECT_EQ(s.at("device").at("R").get<double>(), rho.R);
  EXPECT_EQ(s.at("device_spec").at("kind"), "seeded");
  EXPECT_EQ(s.at("theta_hat")[0].get<double>(), r2r::theta_of(r2r::Rho::nominal())(1));
  EXPECT_EQ(s.at("theta_hat")[6].get<double>(), rho.R);  // R̂ measures the device's coil
  EXPECT_GT(number(s, "J"), 1e-10);                       // θ̂ = θ_nom ≠ θ of the device
}

TEST_F(R2rSim, OperateExplicitRhoIsTheDevice) {
  const fs::path out = tmp_ / "rho";
  const ToolRun r = run({"operate", "--config", nominal_config(), "--rho",
                     "1.7e-3,54,0.0182,2.1e-5,7.6e3,3.9,1.3,0.023,51", "--out", out.string(), "--no-plot"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json d = summary(out).at("device");
  EXPECT_EQ(d.at("m").get<double>(), 1.7e-3);
  EXPECT_EQ(d.at("lambda_sat").get<double>(), 0.023);
  EXPECT_EQ(d.at("R").get<double>(), 51.0);
  EXPECT_EQ(d.at("z_max").get<double>(), 1e-3);  // stops from the config
}

TEST_F(R2rSim, OperateStopsMappingTakesEightThetaHatValues) {
  const std::string cfg = config_with("stops.yaml", "mapping: stops\n");
  std::vector<double> th = nominal_theta_1_6();
  th.push_back(11.55);
  th.push_back(3.88);
  const fs::path exact = tmp_ / "exact", off = tmp_ / "off";
  ToolRun r = run({"operate", "--config", cfg, "--theta-hat", join_numbers(th), "--out", exact.string(), "--no-plot"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  th[6] = 11.0;  // θ̂8 off by 5 %: the prediction, hence J, changes
  r = run({"operate", "--config", cfg, "--theta-hat", join_numbers(th), "--out", off.string(), "--no-plot"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json a = summary(exact), b = summary(off);
  EXPECT_EQ(a.at("mapping"), "stops");
  EXPECT_DOUBLE_EQ(b.at("theta_hat")[7].get<double>(), 11.0);
  EXPECT_LT(number(a, "J"), 1e-10);
  EXPECT_GT(number(b, "J"), 100 * number(a, "J"));
}

TEST_F(R2rSim, OperateWithCvodeAgrees) {
  const fs::path out = tmp_ / "cvode";
  const ToolRun r = run({"operate", "--config", nominal_config(), "--integrator", "cvode", "--out", out.string(),
                     "--no-plot"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json s = summary(out);
  EXPECT_EQ(s.at("integrator"), "cvode");
  EXPECT_LT(number(s, "J"), 1e-10);
  EXPECT_LT(number(s, "v_c"), 0.01);
}

TEST_F(R2rSim, UncontrolledThirtyVoltsSlamsShut) {
  const fs::path out = tmp_ / "u30";
  const ToolRun r = run({"uncontrolled", "--config", nominal_config(), "--voltage", "30", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json s = summary(out);
  EXPECT_GE(number(s, "v_c"), 0.5);
  EXPECT_LE(number(s, "v_c"), 1.5);
  EXPECT_GE(number(s, "t_c"), 2e-3);
  EXPECT_LE(number(s, "t_c"), 4e-3);
  EXPECT_GE(s.at("impacts").get<int>(), 1);
  EXPECT_TRUE(s.at("closed_in_window").get<bool>());
  EXPECT_FALSE(s.at("failure").get<bool>());
  EXPECT_FALSE(s.contains("J"));
  const auto rows = read_csv(out / "operation.csv");
  ASSERT_EQ(rows.size(), 800u);
  for (const auto& row : rows) {
    ASSERT_EQ(row.size(), 7u);
    ASSERT_EQ(std::stod(row[1]), 30.0);
    ASSERT_TRUE(row[3].empty()) << "i_pred must be empty without a prediction";
  }
  if (gnuplot_on_path()) {
    EXPECT_TRUE(is_png(out / "operation.png"));
  }
}

TEST_F(R2rSim, UncontrolledLowVoltageNeedsThePullIn) {
  // 10 V settles at 0.2 A, a flux below the ≈ 0.0157 Wb that moves the armature: the rated voltage closes it.
  const fs::path out = tmp_ / "u10";
  const ToolRun r = run({"uncontrolled", "--config", nominal_config(), "--voltage", "10", "--out", out.string(),
                     "--no-plot"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json s = summary(out);
  EXPECT_FALSE(s.at("closed_in_window").get<bool>());
  EXPECT_FALSE(s.at("failure").get<bool>());
  EXPECT_GT(number(s, "pull_in_duration"), 0.0);
  EXPECT_GT(number(s, "t_c"), 8e-3);
}

struct BadCase {
  const char* name;
  std::vector<std::string> args;  // after "operate --config CFG --out DIR"; "{bad}" swaps the config
  int exit_code;
  std::vector<const char*> message;  // each must appear in stderr
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class R2rSimBadInput : public R2rSim, public ::testing::WithParamInterface<BadCase> {};

TEST_P(R2rSimBadInput, FailsWithAMessageAndWritesNothing) {
  const BadCase& c = GetParam();
  std::string cfg = nominal_config();
  std::vector<std::string> extra;
  for (const auto& a : c.args) {
    if (a == "{missing}")
      cfg = (tmp_ / "missing.yaml").string();
    else if (a == "{unknown-key}")
      cfg = config_with("unknown.yaml", "mapping: paper\nno_such_key: 1\n");
    else
      extra.push_back(a);
  }
  for (const bool precreate : {false, true}) {
    const fs::path out = tmp_ / (precreate ? "existing" : "absent");
    if (precreate) fs::create_directories(out);
    std::vector<std::string> args{"operate", "--config", cfg, "--out", out.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const ToolRun r = run(args);
    EXPECT_EQ(r.exit_code, c.exit_code) << r.err;
    for (const char* m : c.message) EXPECT_NE(r.err.find(m), std::string::npos) << "'" << m << "' not in: " << r.err;
    if (precreate)
      EXPECT_TRUE(entries(out).empty()) << "files left in " << out;
    else
      EXPECT_FALSE(fs::exists(out)) << out << " created on error";
  }
}

std::string theta_list(int j, double value) {
  std::vector<double> th = nominal_theta_1_6();
  th[static_cast<std::size_t>(j - 1)] = value;
  return join_numbers(th);
}

INSTANTIATE_TEST_SUITE_P(
    Operate, R2rSimBadInput,
    ::testing::Values(
        BadCase{"MissingConfig", {"{missing}"}, 2, {"missing.yaml"}},
        BadCase{"UnknownConfigKey", {"{unknown-key}"}, 2, {"unknown.yaml:2", "no_such_key"}},
        BadCase{"RhoWithEightNumbers", {"--rho", "1.6e-3,55,0.0181,2e-5,7.67e3,3.88,1.35,0.0229"}, 2,
                {"--rho", "expected 9", "got 8"}},
        BadCase{"RhoNotANumber", {"--rho", "1.6e-3,55,0.0181,abc,7.67e3,3.88,1.35,0.0229,50"}, 2,
                {"--rho", "element 4", "'abc'"}},
        BadCase{"RhoNegativeMass", {"--rho", "-1.6e-3,55,0.0181,2e-5,7.67e3,3.88,1.35,0.0229,50"}, 2,
                {"rho.m", "-1.6e-3"}},
        BadCase{"RhoAndSeed",
                {"--rho", "1.6e-3,55,0.0181,2e-5,7.67e3,3.88,1.35,0.0229,50", "--seed", "1", "--device-index", "0"},
                2,
                {"--rho", "--seed"}},
        BadCase{"SeedWithoutIndex", {"--seed", "1"}, 2, {"--device-index"}},
        BadCase{"SeedNegative", {"--seed", "-3", "--device-index", "0"}, 2, {"--seed", "-3"}},
        BadCase{"ThetaHatNaN", {"--theta-hat", "34375,0.0125,nan,36768062500,1.35,0.0229"}, 2,
                {"--theta-hat", "'nan'"}},
        BadCase{"ThetaHatFiveValues", {"--theta-hat", "34375,0.0125,-4905553,36768062500,1.35"}, 2,
                {"--theta-hat", "got 5"}},
        BadCase{"ThetaHatEightUnderPaper", {"--theta-hat", theta_list(1, 34375.0) + ",11.55,3.88"}, 2,
                {"--theta-hat", "paper"}},
        BadCase{"ThetaFourTiny", {"--theta-hat", theta_list(4, 1e-3)}, 3, {"infeasible", "sample"}},
        BadCase{"ThetaThreeHuge", {"--theta-hat", theta_list(3, 1e12)}, 3, {"infeasible", "sample 0"}},
        BadCase{"ThetaFourNegative", {"--theta-hat", theta_list(4, -1.0)}, 3, {"infeasible"}},
        BadCase{"UnknownIntegrator", {"--integrator", "rk4"}, 2, {"--integrator", "rk4"}},
        BadCase{"UnknownFlag", {"--bogus"}, 2, {"--bogus"}}),
    [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

TEST_F(R2rSim, UncontrolledRejectsAVoltageOutsideTheSupply) {
  const fs::path out = tmp_ / "u";
  const ToolRun r = run({"uncontrolled", "--config", nominal_config(), "--voltage", "60", "--out", out.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--voltage"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  const ToolRun r2 = run({"uncontrolled", "--config", nominal_config(), "--voltage", "30V", "--out", out.string()});
  EXPECT_EQ(r2.exit_code, 2);
  EXPECT_NE(r2.err.find("'30V'"), std::string::npos) << r2.err;
}

// A failure after some files were complete (summary.json cannot replace a directory) removes them all again.
TEST_F(R2rSim, IoErrorAtTheLastFileLeavesNoOutput) {
  const fs::path out = tmp_ / "blocked";
  fs::create_directories(out / "summary.json" / "occupied");
  const ToolRun r = run({"operate", "--config", nominal_config(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("summary.json"), std::string::npos) << r.err;
  EXPECT_EQ(entries(out), std::vector<std::string>{"summary.json"});
}

TEST_F(R2rSim, OutputDirectoryThatCannotBeCreatedIsAnIoError) {
  write_text(tmp_ / "file", "x");
  const ToolRun r = run({"operate", "--config", nominal_config(), "--out", (tmp_ / "file" / "sub").string()});
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("file/sub"), std::string::npos) << r.err;
}

TEST_F(R2rSim, HelpDocumentsExitCodesAndOutputs) {
  const ToolRun top = run({"--help"});
  EXPECT_EQ(top.exit_code, 0);
  EXPECT_NE(top.out.find("operate"), std::string::npos);
  EXPECT_NE(top.out.find("uncontrolled"), std::string::npos);
  EXPECT_NE(top.out.find("Exit codes"), std::string::npos);
  for (const char* sub : {"operate", "uncontrolled"}) {
    const ToolRun r = run({sub, "--help"});
    EXPECT_EQ(r.exit_code, 0);
    for (const char* m : {"operation.csv", "summary.json", "operation.png", "gnuplot-nox", "null", "Exit codes"})
      EXPECT_NE(r.out.find(m), std::string::npos) << sub << " --help lacks '" << m << "'";
  }
  EXPECT_EQ(run({}).exit_code, 2);  // a subcommand is required
}

}  // namespace
