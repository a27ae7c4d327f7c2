// The Monte Carlo's data as users load them and the runs they compare, with real r2r-sim processes on small N:
// `export` to HDF5 and CSV read back with Debian's h5py and pandas (tests/tools/check_export.py: the same numbers
// in both, and the percentiles r2r-sim reported recomputed from them); `montecarlo --device-index` records that
// are the full run's, bit for bit; refusals of incomplete runs and bad selections; and
// scripts/compare-montecarlo.sh refusing runs on different devices, noise or plant.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/tool_process.hpp"

namespace fs = std::filesystem;

namespace {

using r2r::testing::read_text;
using r2r::testing::shell_quote;
using r2r::testing::split;
using r2r::testing::ToolRun;

// Debian's python3 (not another one on PATH): python3-h5py and python3-pandas install into it.
constexpr const char* kPython = "/usr/bin/python3";

bool python_has(const char* modules) {
  return std::system((std::string(kPython) + " -c 'import " + modules + "' >/dev/null 2>&1").c_str()) == 0;
}

class MonteCarloData : public r2r::testing::ToolTest {
 protected:
  void SetUp() override {
    ToolTest::SetUp();
    // 6 devices in chunks of 4 (two record files per strategy), 30 operations, both default strategies.
    config_ = (tmp_ / "mc.yaml").string();
    std::ofstream(config_) << read_text(fs::path(R2R_SOURCE_DIR) / "configs" / "nominal.yaml")
                           << "\nmontecarlo:\n  devices: 6\n  operations: 30\n  seed: 1\n  chunk_devices: 4\n";
  }
  ToolRun sim(const std::vector<std::string>& args) { return run_exe(R2R_SIM_EXE, args); }
  ToolRun montecarlo(const std::string& dir, std::vector<std::string> extra = {}) {
    std::vector<std::string> args{"montecarlo", "--config", config_, "--out", (tmp_ / dir).string(), "--no-plot"};
    args.insert(args.end(), extra.begin(), extra.end());
    return sim(args);
  }
  // The rows of <label>.csv of an export whose device is `device`.
  static std::vector<std::string> rows_of(const fs::path& csv, std::uint64_t device) {
    std::vector<std::string> out;
    for (const std::string& line : split(read_text(csv), '\n'))
      if (line.rfind(std::to_string(device) + ",", 0) == 0) out.push_back(line);
    return out;
  }
  std::string config_;
};

TEST_F(MonteCarloData, ExportReadsBackWithH5pyAndPandas) {
  if (!python_has("h5py, pandas, numpy"))
    GTEST_SKIP() << "Debian's python3-h5py and python3-pandas are not installed (scripts/setup.sh installs them)";
  ASSERT_EQ(montecarlo("run").exit_code, 0);
  const ToolRun h5 = sim({"export", (tmp_ / "run").string()});
  ASSERT_EQ(h5.exit_code, 0) << h5.err;
  EXPECT_TRUE(fs::exists(tmp_ / "run" / "montecarlo.h5"));
  const ToolRun csv = sim({"export", (tmp_ / "run").string(), "--format", "csv", "--out", (tmp_ / "csv").string()});
  ASSERT_EQ(csv.exit_code, 0) << csv.err;
  for (const char* f : {"r2r_im.csv", "r2r_im_devices.csv", "r2r_dm.csv", "r2r_dm_devices.csv", "metadata.json"})
    EXPECT_TRUE(fs::exists(tmp_ / "csv" / f)) << f;
  const std::string header = split(read_text(tmp_ / "csv" / "r2r_im.csv"), '\n').front();
  EXPECT_EQ(header.rfind("device,k,v_c,t_c_error,t_near_error,nrmse_z,J,theta1_ratio,", 0), 0u) << header;
  const ToolRun check = run_exe(kPython, {R2R_SOURCE_DIR "/tests/tools/check_export.py", (tmp_ / "run").string(),
                                          (tmp_ / "run" / "montecarlo.h5").string(), (tmp_ / "csv").string()});
  EXPECT_EQ(check.exit_code, 0) << check.out << check.err;
  EXPECT_NE(check.out.find("check_export: 0 failed"), std::string::npos) << check.out;
}

TEST_F(MonteCarloData, DeviceIndexRecordsAreTheFullRunsBitForBit) {
  ASSERT_EQ(montecarlo("full").exit_code, 0);
  const ToolRun some = montecarlo("some", {"--device-index", "4,1"});
  ASSERT_EQ(some.exit_code, 0) << some.err;
  const nlohmann::json summary = nlohmann::json::parse(read_text(tmp_ / "some" / "summary.json"));
  EXPECT_EQ(summary.at("devices"), 2);
  EXPECT_EQ(summary.at("device_index"), nlohmann::json({1, 4}));
  for (const auto& s : summary.at("strategies")) {
    const std::uint64_t worst = s.at("worst_nrmse_z").at("device").get<std::uint64_t>();
    EXPECT_TRUE(worst == 1 || worst == 4) << worst;
  }
  EXPECT_EQ(split(read_text(tmp_ / "some" / "r2r_im" / "percentiles.csv"), '\n').size(), 1u + 30u + 1u);
  ASSERT_EQ(sim({"export", (tmp_ / "full").string(), "--format", "csv"}).exit_code, 0);
  const ToolRun e = sim({"export", (tmp_ / "some").string(), "--format", "csv"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  for (const char* label : {"r2r_im", "r2r_dm"}) {
    const fs::path a = tmp_ / "full" / "csv" / (std::string(label) + ".csv");
    const fs::path b = tmp_ / "some" / "csv" / (std::string(label) + ".csv");
    EXPECT_EQ(split(read_text(b), '\n').size(), 1u + 2u * 30u + 1u);  // header, two devices, final newline
    for (std::uint64_t device : {1u, 4u}) {
      const std::vector<std::string> x = rows_of(a, device), y = rows_of(b, device);
      EXPECT_EQ(x.size(), 30u);
      EXPECT_TRUE(x == y) << label << ": device " << device << " differs from the full run's";
    }
    EXPECT_TRUE(rows_of(b, 0).empty());
  }
}

TEST_F(MonteCarloData, BadSelectionsAndIncompleteRunsAreRefused) {
  const ToolRun beyond = montecarlo("a", {"--device-index", "2,6"});
  EXPECT_EQ(beyond.exit_code, 2);
  EXPECT_NE(beyond.err.find("device 6 is not among the N = 6 devices"), std::string::npos) << beyond.err;
  const ToolRun word = montecarlo("b", {"--device-index", "1,x"});
  EXPECT_EQ(word.exit_code, 2);
  EXPECT_NE(word.err.find("'x' is not a device index"), std::string::npos) << word.err;
  const ToolRun resume = montecarlo("c", {"--device-index", "1", "--resume"});
  EXPECT_EQ(resume.exit_code, 2);
  EXPECT_NE(resume.err.find("no --resume"), std::string::npos) << resume.err;
  for (const char* dir : {"a", "b", "c"}) EXPECT_FALSE(fs::exists(tmp_ / dir)) << dir;
  // An interrupted run has devices missing: export says so instead of writing part of it.
  const ToolRun stopped = montecarlo("stopped", {"--stop-after-devices", "3"});
  ASSERT_NE(stopped.exit_code, 0);
  const ToolRun e = sim({"export", (tmp_ / "stopped").string()});
  EXPECT_EQ(e.exit_code, 2);
  EXPECT_NE(e.err.find("--resume"), std::string::npos) << e.err;
  EXPECT_FALSE(fs::exists(tmp_ / "stopped" / "montecarlo.h5"));
  // A record file that is not the run's is named.
  ASSERT_EQ(montecarlo("ok").exit_code, 0);
  const fs::path chunk = tmp_ / "ok" / "records" / "r2r_dm" / "chunk-000001.rec";
  std::string bytes = read_text(chunk);
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x40);
  std::ofstream(chunk, std::ios::binary) << bytes;
  const ToolRun corrupt = sim({"export", (tmp_ / "ok").string(), "--format", "csv"});
  EXPECT_EQ(corrupt.exit_code, 2);
  EXPECT_NE(corrupt.err.find("chunk-000001.rec"), std::string::npos) << corrupt.err;
  EXPECT_FALSE(fs::exists(tmp_ / "ok" / "csv"));
}

TEST_F(MonteCarloData, CompareRefusesRunsOnOtherDevicesNoiseOrPlant) {
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) GTEST_SKIP() << "gnuplot not on PATH";
  ASSERT_EQ(montecarlo("s1").exit_code, 0);
  ASSERT_EQ(montecarlo("s2", {"--seed", "2"}).exit_code, 0);
  ASSERT_EQ(montecarlo("k20", {"--operations", "20"}).exit_code, 0);
  const std::string script = R2R_SOURCE_DIR "/scripts/compare-montecarlo.sh";
  auto compare = [&](const std::string& a, const std::string& b) {
    return run_exe("/bin/bash", {script, (tmp_ / "cmp").string(), "a=" + (tmp_ / a / "r2r_im").string(),
                                 "b=" + (tmp_ / b / "r2r_im").string()});
  };
  const ToolRun seed = compare("s1", "s2");
  EXPECT_EQ(seed.exit_code, 2);
  EXPECT_NE(seed.err.find("seed: 1 in"), std::string::npos) << seed.err;
  const ToolRun k = compare("s1", "k20");
  EXPECT_EQ(k.exit_code, 2);
  EXPECT_NE(k.err.find("K (operations): 30"), std::string::npos) << k.err;
  EXPECT_FALSE(fs::exists(tmp_ / "cmp" / "fig_a_v_c.png"));
  // Another plant section: another plant.
  std::string text = read_text(config_);
  const auto at = text.find("substeps: 1 ");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 12, "substeps: 2 ");
  std::ofstream(tmp_ / "plant.yaml") << text;
  ASSERT_EQ(sim({"montecarlo", "--config", (tmp_ / "plant.yaml").string(), "--out", (tmp_ / "p").string(), "--no-plot"})
                .exit_code,
            0);
  const ToolRun plant = compare("s1", "p");
  EXPECT_EQ(plant.exit_code, 2);
  EXPECT_NE(plant.err.find("plant:"), std::string::npos) << plant.err;
  // The same devices, noise and plant: drawn.
  const ToolRun same = compare("s1", "s1");
  EXPECT_EQ(same.exit_code, 0) << same.err;
  EXPECT_TRUE(r2r::testing::is_png(tmp_ / "cmp" / "fig_a_v_c.png"));
}

}  // namespace
