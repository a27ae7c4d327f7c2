// r2r-sim montecarlo / merge / sensitivity as real processes on small N: the same bytes for any thread count,
// after an interrupt and a resume, and from shards and merge; valid figures; refused damage.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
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

// The files a single run writes whose bytes must not depend on how the run was done.
const std::vector<std::string> kResultFiles{"r2r_im/percentiles.csv", "r2r_dm/percentiles.csv", "r2r_im/worst.csv",
                                            "r2r_dm/worst.csv",       "sensitivity.csv",        "sensitivity.md",
                                            "summary.json",           "report.md"};
const std::vector<std::string> kFigures{"fig_a_v_c",     "fig_b_nrmse_z",      "fig_c_t_c_error",
                                        "fig_d_worst_z", "fig_e_theta_r2r_im", "fig_e_theta_r2r_dm"};

class MonteCarloCli : public r2r::testing::ToolTest {
 protected:
  void SetUp() override {
    ToolTest::SetUp();
    // The shipped physics with a small experiment: 12 devices in chunks of 4, 40 operations.
    config_ = (tmp_ / "mc.yaml").string();
    std::ofstream(config_) << read_text(fs::path(R2R_SOURCE_DIR) / "configs" / "nominal.yaml")
                           << "\nmontecarlo:\n  devices: 12\n  operations: 40\n  seed: 1\n  chunk_devices: 4\n";
  }
  ToolRun run(const std::vector<std::string>& args) { return run_exe(R2R_SIM_EXE, args); }
  ToolRun montecarlo(const std::string& dir, std::vector<std::string> extra = {}) {
    std::vector<std::string> args{"montecarlo", "--config", config_, "--out", (tmp_ / dir).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return run(args);
  }
  void expect_same_results(const std::string& a, const std::string& b, bool figures) {
    for (const std::string& f : kResultFiles) {
      const std::string x = read_text(tmp_ / a / f), y = read_text(tmp_ / b / f);
      EXPECT_FALSE(x.empty()) << a << "/" << f;
      EXPECT_TRUE(x == y) << f << " differs between " << a << " and " << b;
    }
    if (!figures) return;
    for (const std::string& fig : kFigures)
      for (const char* ext : {".png", ".svg"}) {
        const std::string name = "figures/" + fig + ext;
        EXPECT_TRUE(read_text(tmp_ / a / name) == read_text(tmp_ / b / name)) << name << ": " << a << " vs " << b;
      }
  }

  std::string config_;
};

TEST_F(MonteCarloCli, SameBytesWithOneAndTwoThreads) {
  const ToolRun one = montecarlo("t1", {"--threads", "1", "--no-plot"});
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const ToolRun two = montecarlo("t2", {"--threads", "2", "--no-plot"});
  ASSERT_EQ(two.exit_code, 0) << two.err;
  expect_same_results("t1", "t2", false);
  // The table has a row per operation and the columns of every quantity.
  const std::string csv = read_text(tmp_ / "t1" / "r2r_im" / "percentiles.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 41);
  EXPECT_EQ(csv.rfind("k,v_c_p10,v_c_p25,v_c_p50,v_c_p75,v_c_p90,v_c_rel_p10", 0), 0u) << csv.substr(0, 200);
  EXPECT_NE(csv.find("theta6_ratio_p90,not_closed,failures,fallbacks,clipped\n"), std::string::npos);
  // Another seed gives other devices: the test can fail.
  const ToolRun other = montecarlo("t3", {"--seed", "2", "--no-plot"});
  ASSERT_EQ(other.exit_code, 0) << other.err;
  EXPECT_NE(read_text(tmp_ / "t1" / "r2r_im" / "percentiles.csv"), read_text(tmp_ / "t3" / "r2r_im" / "percentiles.csv"));
}

TEST_F(MonteCarloCli, InterruptAndResumeGiveTheSameResults) {
  ASSERT_EQ(montecarlo("full", {"--no-plot"}).exit_code, 0);
  // Units run chunk by chunk (4 devices × 2 strategies): stopping after 11 leaves chunk 0 of both strategies
  // complete (8 units) and chunk 1 of r2r_im unfinished (3 of 4).
  const ToolRun stopped = montecarlo("part", {"--no-plot", "--stop-after-devices", "11"});
  EXPECT_EQ(stopped.exit_code, 5) << stopped.err;
  EXPECT_NE(stopped.err.find("--resume"), std::string::npos) << stopped.err;
  EXPECT_TRUE(fs::exists(tmp_ / "part" / "records" / "r2r_im" / "chunk-000000.rec"));
  EXPECT_TRUE(fs::exists(tmp_ / "part" / "records" / "r2r_dm" / "chunk-000000.rec"));
  EXPECT_FALSE(fs::exists(tmp_ / "part" / "records" / "r2r_im" / "chunk-000001.rec"));
  EXPECT_FALSE(fs::exists(tmp_ / "part" / "report.md"));
  // Without --resume the earlier records are not silently overwritten.
  const ToolRun again = montecarlo("part", {"--no-plot"});
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(again.err.find("--resume"), std::string::npos) << again.err;
  const ToolRun resumed = montecarlo("part", {"--no-plot", "--resume"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.out.find("16 units run, 8 resumed"), std::string::npos) << resumed.out;
  expect_same_results("full", "part", false);
  // A deleted chunk (a crash before its rename) is simply run again.
  fs::remove(tmp_ / "part" / "records" / "r2r_dm" / "chunk-000002.rec");
  const ToolRun rerun = montecarlo("part", {"--no-plot", "--resume"});
  ASSERT_EQ(rerun.exit_code, 0) << rerun.err;
  EXPECT_NE(rerun.out.find("4 units run, 20 resumed"), std::string::npos) << rerun.out;
  expect_same_results("full", "part", false);
}

TEST_F(MonteCarloCli, CorruptOrForeignChunksAreRefusedByName) {
  ASSERT_EQ(montecarlo("a", {"--no-plot", "--stop-after-devices", "8"}).exit_code, 5);
  const fs::path chunk = tmp_ / "a" / "records" / "r2r_im" / "chunk-000000.rec";
  std::string bytes = read_text(chunk);
  ASSERT_GT(bytes.size(), 1000u);
  bytes[bytes.size() / 2] ^= 0x01;
  std::ofstream(chunk, std::ios::binary | std::ios::trunc) << bytes;
  const ToolRun corrupt = montecarlo("a", {"--no-plot", "--resume"});
  EXPECT_EQ(corrupt.exit_code, 2);
  EXPECT_NE(corrupt.err.find(chunk.string()), std::string::npos) << corrupt.err;
  EXPECT_NE(corrupt.err.find("checksum"), std::string::npos) << corrupt.err;
  // A chunk of another run (another seed) in its place.
  ASSERT_EQ(montecarlo("b", {"--no-plot", "--seed", "7", "--stop-after-devices", "8"}).exit_code, 5);
  fs::copy_file(tmp_ / "b" / "records" / "r2r_im" / "chunk-000000.rec", chunk, fs::copy_options::overwrite_existing);
  fs::remove(tmp_ / "a" / "manifest.json");  // so that the record file itself is what refuses
  const ToolRun foreign = montecarlo("a", {"--no-plot", "--resume"});
  EXPECT_EQ(foreign.exit_code, 2);
  EXPECT_NE(foreign.err.find(chunk.string()), std::string::npos) << foreign.err;
  EXPECT_NE(foreign.err.find("another run"), std::string::npos) << foreign.err;
}

TEST_F(MonteCarloCli, ShardsAndMergeEqualTheSingleRun) {
  const bool plots = gnuplot_on_path();
  const std::vector<std::string> plot_flag = plots ? std::vector<std::string>{} : std::vector<std::string>{"--no-plot"};
  ASSERT_EQ(montecarlo("single", plot_flag).exit_code, 0);
  for (const char* shard : {"0/3", "1/3", "2/3"}) {
    const std::string dir = std::string("shard") + shard[0];
    const ToolRun r = montecarlo(dir, {"--shard", shard});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(fs::exists(tmp_ / dir / "report.md")) << "a shard writes records only";
    EXPECT_TRUE(fs::exists(tmp_ / dir / "records" / "r2r_im" / (std::string("chunk-000000.shard-") + shard[0] + "-of-3.rec")));
  }
  // Two shards are not the whole run.
  const ToolRun partial = run({"merge", "--out", (tmp_ / "m2").string(), (tmp_ / "shard0").string(), (tmp_ / "shard1").string()});
  EXPECT_EQ(partial.exit_code, 2);
  EXPECT_NE(partial.err.find("missing e.g. 2"), std::string::npos) << partial.err;
  // The same shard twice overlaps.
  const ToolRun twice = run({"merge", "--out", (tmp_ / "m3").string(), (tmp_ / "shard0").string(), (tmp_ / "shard0").string()});
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_NE(twice.err.find("already recorded"), std::string::npos) << twice.err;

  std::vector<std::string> merge{"merge", "--out", (tmp_ / "merged").string(), (tmp_ / "shard2").string(),
                                 (tmp_ / "shard0").string(), (tmp_ / "shard1").string()};
  merge.insert(merge.end(), plot_flag.begin(), plot_flag.end());
  const ToolRun merged = run(merge);
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  expect_same_results("single", "merged", plots);
}

// The records are streamed: the summary reads the chunk files back in passes of operations. Any number of passes,
// the records of a --device-index run of every device (kept in memory) and a merge give the same bytes.
TEST_F(MonteCarloCli, StreamedRecordsInAnyNumberOfPassesGiveTheBytesOfRecordsInMemory) {
  ASSERT_EQ(montecarlo("one_pass", {"--no-plot"}).exit_code, 0);
  // 1 byte: one operation per pass, 40 passes; 60 kB: a few operations per pass.
  for (const char* budget : {"1", "60000"}) {
    const std::string dir = std::string("budget") + budget;
    const ToolRun r = montecarlo(dir, {"--no-plot", "--summary-memory", budget});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    expect_same_results("one_pass", dir, false);
  }
  const ToolRun all = montecarlo("in_memory", {"--no-plot", "--device-index", "0,1,2,3,4,5,6,7,8,9,10,11"});
  ASSERT_EQ(all.exit_code, 0) << all.err;
  for (const char* f : {"r2r_im/percentiles.csv", "r2r_dm/percentiles.csv", "r2r_im/worst.csv", "r2r_dm/worst.csv"}) {
    const std::string x = read_text(tmp_ / "one_pass" / f);
    EXPECT_FALSE(x.empty()) << f;
    EXPECT_TRUE(x == read_text(tmp_ / "in_memory" / f)) << f << " differs between streamed and in-memory records";
  }
  for (const char* shard : {"0/2", "1/2"}) {
    const ToolRun r = montecarlo(std::string("half") + shard[0], {"--shard", shard, "--no-plot"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const ToolRun merged = run({"merge", "--out", (tmp_ / "merged").string(), (tmp_ / "half1").string(),
                              (tmp_ / "half0").string(), "--no-plot", "--summary-memory", "1"});
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  expect_same_results("one_pass", "merged", false);
}

// Devices of a chunk in lock-step (--lanes, the default 8) or one at a time: the same bytes, record files too.
TEST_F(MonteCarloCli, LanesGiveTheBytesOfDevicesOneAtATime) {
  ASSERT_EQ(montecarlo("lanes1", {"--no-plot", "--lanes", "1"}).exit_code, 0);
  ASSERT_EQ(montecarlo("lanes8", {"--no-plot", "--lanes", "8", "--threads", "2"}).exit_code, 0);
  ASSERT_EQ(montecarlo("lanes3", {"--no-plot", "--lanes", "3", "--threads", "1"}).exit_code, 0);
  for (const char* other : {"lanes8", "lanes3"}) {
    expect_same_results("lanes1", other, false);
    for (const char* label : {"r2r_im", "r2r_dm"})
      for (const char* chunk : {"chunk-000000.rec", "chunk-000001.rec", "chunk-000002.rec"}) {
        const fs::path rec = fs::path("records") / label / chunk;
        const std::string a = read_text(tmp_ / "lanes1" / rec);
        EXPECT_FALSE(a.empty()) << rec;
        EXPECT_TRUE(a == read_text(tmp_ / other / rec)) << rec << " differs with " << other;
      }
  }
  EXPECT_EQ(montecarlo("lanes0", {"--no-plot", "--lanes", "0"}).exit_code, 2);
}

// PNG: the 8-byte signature, then the IHDR chunk with a plausible size.
void expect_png(const fs::path& p) {
  const std::string b = read_text(p);
  ASSERT_GT(b.size(), 33u) << p;
  EXPECT_EQ(b.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << p;
  EXPECT_EQ(b.substr(12, 4), "IHDR") << p;
  auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned>(static_cast<unsigned char>(b[at])) << 24) |
           (static_cast<unsigned>(static_cast<unsigned char>(b[at + 1])) << 16) |
           (static_cast<unsigned>(static_cast<unsigned char>(b[at + 2])) << 8) |
           static_cast<unsigned>(static_cast<unsigned char>(b[at + 3]));
  };
  EXPECT_EQ(be32(16), 800u + (p.filename().string().find("theta") != std::string::npos ? 100u : 0u)) << p;
  EXPECT_GE(be32(20), 500u) << p;
  EXPECT_LT(b.size(), 400u * 1024u) << p;
}

void expect_svg(const fs::path& p) {
  const std::string s = read_text(p);
  EXPECT_NE(s.find("<svg"), std::string::npos) << p;
  EXPECT_NE(s.find("</svg>"), std::string::npos) << p;
  EXPECT_NE(s.find("<path"), std::string::npos) << p << ": nothing drawn";
}

TEST_F(MonteCarloCli, SmallRunWritesFiguresReportAndSensitivity) {
  if (!gnuplot_on_path()) GTEST_SKIP() << "gnuplot not on PATH";
  const ToolRun r = run({"montecarlo", "--config", config_, "--out", (tmp_ / "small").string(), "--devices", "20",
                         "--operations", "100"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const std::string& fig : kFigures) {
    expect_png(tmp_ / "small" / "figures" / (fig + ".png"));
    expect_svg(tmp_ / "small" / "figures" / (fig + ".svg"));
  }
  const std::string report = read_text(tmp_ / "small" / "report.md");
  for (const char* needle : {"![(a) v_c](figures/fig_a_v_c.png)", "| v_c / v_c,uncontrolled: p50, p90 |", "`r2r_im`",
                             "`r2r_dm`", "θ̂_j converged", "| 6 | lambda_sat |"})
    EXPECT_NE(report.find(needle), std::string::npos) << needle;
  const nlohmann::json summary = nlohmann::json::parse(read_text(tmp_ / "small" / "summary.json"));
  EXPECT_EQ(summary.at("devices"), 20);
  EXPECT_EQ(summary.at("operations"), 100);
  ASSERT_EQ(summary.at("strategies").size(), 2u);
  // Adaptation lowers the impact speed below the uncontrolled one (which is the reference: v_c_rel ≈ 1).
  const double p50 = summary.at("strategies")[0].at("at_K").at("v_c_rel").at("p50").get<double>();
  EXPECT_GT(p50, 0.0);
  EXPECT_LT(p50, 0.5);
  // The worst devices' trajectories: a row per sample.
  const std::string worst = read_text(tmp_ / "small" / "r2r_im" / "worst.csv");
  EXPECT_EQ(std::count(worst.begin(), worst.end(), '\n'), 1 + 2 * 800);  // one block per criterion
  EXPECT_EQ(worst.rfind("criterion,device,value,t,z_ref,z\nnrmse_z,", 0), 0u);

  // `sensitivity` prints the same table the report embeds.
  const ToolRun s = run({"sensitivity", "--config", config_});
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_EQ(s.out, read_text(tmp_ / "small" / "sensitivity.md"));
  EXPECT_NE(s.out.find("| 4 | k_g^2/m |"), std::string::npos) << s.out;
}

TEST_F(MonteCarloCli, BadInputIsRefusedBeforeAnyWork) {
  const ToolRun shard = montecarlo("x", {"--shard", "3/3"});
  EXPECT_EQ(shard.exit_code, 2);
  EXPECT_NE(shard.err.find("--shard"), std::string::npos) << shard.err;
  const ToolRun devices = montecarlo("x", {"--devices", "0"});
  EXPECT_EQ(devices.exit_code, 2);
  EXPECT_NE(devices.err.find("devices: must be at least 1"), std::string::npos) << devices.err;
  std::ofstream(tmp_ / "bad.yaml") << "strategies:\n  - {id: no_such_strategy}\n";
  const ToolRun unknown = run({"montecarlo", "--config", (tmp_ / "bad.yaml").string(), "--out", (tmp_ / "y").string()});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("no_such_strategy"), std::string::npos) << unknown.err;
  EXPECT_FALSE(fs::exists(tmp_ / "y" / "records"));
}

}  // namespace
