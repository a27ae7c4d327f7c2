// The exit codes of r2r-sim montecarlo and merge that a batch system acts on, and what the job array script
// (scripts/r2r-sim-array.sbatch) does with them, on small N as real processes and real signals:
//   - SIGTERM mid-run: exit 5, the complete chunks kept, a repeated SIGTERM the same as one; --resume completes;
//   - merge of a set with an incomplete shard: exit 5 naming it, nothing written; with a shard not given: exit 2;
//   - the script requeues a task (`scontrol requeue ARRAYJOB_TASK`, here a stand-in that records its arguments)
//     that was interrupted after completing a chunk, and no other: not a complete one, not one that failed, not
//     one that made no progress, not one requeued R2R_MAX_REQUEUES times; it forwards the batch shell's SIGTERM.
// Every wait is for an event (a line r2r-sim prints, a process that ends); the time limits only stop a hang.
#include <signal.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "daemon/daemon_test_support.hpp"
#include "support/tool_process.hpp"

namespace fs = std::filesystem;

namespace {

using r2r::daemon_test::Process;
using r2r::daemon_test::wait_until;
using r2r::testing::read_text;
using r2r::testing::ToolRun;

const std::vector<std::string> kResultFiles{"r2r_im/percentiles.csv", "r2r_dm/percentiles.csv", "sensitivity.csv",
                                            "summary.json", "report.md"};
constexpr double kHang = 120;  // s: only a hung process takes this long

class MonteCarloExit : public r2r::testing::ToolTest {
 protected:
  void SetUp() override {
    ToolTest::SetUp();
    // 12 devices in chunks of 4, 40 operations, both default strategies: 24 work units, 6 chunk files.
    config_ = (tmp_ / "mc.yaml").string();
    std::ofstream(config_) << read_text(fs::path(R2R_SOURCE_DIR) / "configs" / "nominal.yaml")
                           << "\nmontecarlo:\n  devices: 12\n  operations: 40\n  seed: 1\n  chunk_devices: 4\n";
  }
  std::vector<std::string> montecarlo_args(const std::string& dir, std::vector<std::string> extra = {}) const {
    std::vector<std::string> args{"montecarlo", "--config", config_, "--out", (tmp_ / dir).string(), "--no-plot"};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  ToolRun run(const std::vector<std::string>& args) { return run_exe(R2R_SIM_EXE, args); }
  ToolRun merge(const std::string& out, const std::vector<std::string>& dirs) {
    std::vector<std::string> args{"merge", "--out", (tmp_ / out).string(), "--no-plot"};
    for (const std::string& d : dirs) args.push_back((tmp_ / d).string());
    return run(args);
  }
  int chunk_files(const std::string& dir) const {
    int n = 0;
    for (const auto& e : fs::recursive_directory_iterator(tmp_ / dir / "records"))
      n += e.path().extension() == ".rec" ? 1 : 0;
    return n;
  }
  bool complete(const std::string& dir) const {
    return nlohmann::json::parse(read_text(tmp_ / dir / "manifest.json")).at("complete").get<bool>();
  }
  void expect_same_results(const std::string& a, const std::string& b) const {
    for (const std::string& f : kResultFiles) {
      const std::string x = read_text(tmp_ / a / f);
      EXPECT_FALSE(x.empty()) << a << "/" << f;
      EXPECT_TRUE(x == read_text(tmp_ / b / f)) << f << " differs between " << a << " and " << b;
    }
  }
  // Starts `argv` in the background with its output in tmp_/<name>.out|err.
  void start(Process* p, const std::string& name, const std::vector<std::string>& argv) const {
    p->start(argv, tmp_ / (name + ".out"), tmp_ / (name + ".err"));
  }

  std::string config_;
};

TEST_F(MonteCarloExit, SigtermMidRunExits5KeepsChunksAndResumeCompletes) {
  ASSERT_EQ(run(montecarlo_args("full")).exit_code, 0);
  // 8 work units are chunk 0 of both strategies; then the run waits for a signal (the test hook).
  std::vector<std::string> argv{R2R_SIM_EXE};
  for (const std::string& a : montecarlo_args("part", {"--threads", "2", "--hold-after-devices", "8"})) argv.push_back(a);
  Process p;
  start(&p, "held", argv);
  ASSERT_TRUE(wait_until([&] { return p.err().find("holding after 8 work units") != std::string::npos; }, kHang))
      << p.err();
  EXPECT_EQ(chunk_files("part"), 2);
  // As a batch system may: the same signal through two paths. The second must not turn into an abort.
  p.signal(SIGTERM);
  p.signal(SIGTERM);
  EXPECT_EQ(p.wait(kHang), 5) << p.err();
  EXPECT_NE(p.err().find("2 chunk files written in this run are kept"), std::string::npos) << p.err();
  EXPECT_NE(p.err().find("--resume"), std::string::npos) << p.err();
  EXPECT_EQ(chunk_files("part"), 2);
  EXPECT_FALSE(complete("part"));
  EXPECT_FALSE(fs::exists(tmp_ / "part" / "report.md"));

  // The hook holds only a run that has nothing to resume, so the requeued command line completes.
  const ToolRun resumed = run(montecarlo_args("part", {"--resume", "--hold-after-devices", "8"}));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.out.find("16 units run, 8 resumed"), std::string::npos) << resumed.out;
  EXPECT_TRUE(complete("part"));
  expect_same_results("full", "part");
}

TEST_F(MonteCarloExit, MergeRefusesAnIncompleteSetNamingTheShard) {
  ASSERT_EQ(run(montecarlo_args("single")).exit_code, 0);
  ASSERT_EQ(run(montecarlo_args("s0", {"--shard", "0/3"})).exit_code, 0);
  ASSERT_EQ(run(montecarlo_args("s2", {"--shard", "2/3"})).exit_code, 0);
  // Shard 1/3 holds devices 1, 4, 7, 10; its first two units are device 1 of both strategies (chunk 0).
  ASSERT_EQ(run(montecarlo_args("s1", {"--shard", "1/3", "--stop-after-devices", "2"})).exit_code, 5);

  const ToolRun incomplete = merge("m", {"s0", "s1", "s2"});
  EXPECT_EQ(incomplete.exit_code, 5) << incomplete.err;
  EXPECT_NE(incomplete.err.find("incomplete set"), std::string::npos) << incomplete.err;
  EXPECT_NE(incomplete.err.find((tmp_ / "s1").string() + " (shard 1/3): not complete; 1 of 4 devices of 'r2r_im', "
                                "1 of 4 devices of 'r2r_dm' recorded"),
            std::string::npos)
      << incomplete.err;
  EXPECT_NE(incomplete.err.find("--resume"), std::string::npos) << incomplete.err;
  EXPECT_EQ(incomplete.err.find("shards not given"), std::string::npos) << incomplete.err;
  EXPECT_TRUE(entries(tmp_ / "m").empty()) << "an incomplete set writes nothing";

  // A shard not given at all is an input mistake, not an unfinished shard.
  const ToolRun not_given = merge("m", {"s0", "s2"});
  EXPECT_EQ(not_given.exit_code, 2) << not_given.err;
  EXPECT_NE(not_given.err.find("shards not given: 1/3"), std::string::npos) << not_given.err;
  EXPECT_EQ(not_given.err.find("incomplete set"), std::string::npos) << not_given.err;

  ASSERT_EQ(run(montecarlo_args("s1", {"--shard", "1/3", "--resume"})).exit_code, 0);
  const ToolRun merged = merge("m", {"s0", "s1", "s2"});
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  EXPECT_EQ(merged.err.find("warning"), std::string::npos) << merged.err;
  expect_same_results("single", "m");
}

// scripts/r2r-sim-array.sbatch run as Slurm would run array task 1 of 3 (job 77), with a stand-in scontrol.
class ArrayScript : public MonteCarloExit {
 protected:
  void SetUp() override {
    MonteCarloExit::SetUp();
    fs::create_directories(tmp_ / "bin");
    const fs::path scontrol = tmp_ / "bin" / "scontrol";
    std::ofstream(scontrol) << "#!/bin/sh\necho \"$*\" >>" << (tmp_ / "scontrol.log").string() << "\n";
    fs::permissions(scontrol, fs::perms::owner_all);
  }
  std::vector<std::string> script_argv(int restarts, std::vector<std::string> extra,
                                       const std::string& max_requeues = "20") const {
    std::vector<std::string> argv{"/usr/bin/env",
                                  "PATH=" + (tmp_ / "bin").string() + ":" + std::getenv("PATH"),
                                  "R2R_SIM=" R2R_SIM_EXE,
                                  "SLURM_ARRAY_JOB_ID=77",
                                  "SLURM_ARRAY_TASK_ID=1",
                                  "SLURM_ARRAY_TASK_COUNT=3",
                                  "SLURM_CPUS_PER_TASK=2",
                                  "SLURM_RESTART_COUNT=" + std::to_string(restarts),
                                  "R2R_MAX_REQUEUES=" + max_requeues,
                                  "bash",
                                  std::string(R2R_SOURCE_DIR) + "/scripts/r2r-sim-array.sbatch",
                                  "montecarlo",
                                  config_,
                                  (tmp_ / "out").string(),
                                  "--no-plot"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  }
  // Runs the script to its end: {exit code, stderr}.
  std::pair<int, std::string> task(int restarts, std::vector<std::string> extra, const std::string& name,
                                   const std::string& max_requeues = "20") {
    Process p;
    start(&p, name, script_argv(restarts, std::move(extra), max_requeues));
    const int code = p.wait(kHang);
    return {code, p.err()};
  }
  std::string requeues() const { return read_text(tmp_ / "scontrol.log"); }
};

TEST_F(ArrayScript, RequeuesAnInterruptedTaskOnlyAfterProgress) {
  // Interrupted after 2 units (device 1 of both strategies: 2 chunk files): requeued, as this task alone.
  auto [code, err] = task(0, {"--stop-after-devices", "2"}, "run1");
  EXPECT_EQ(code, 5) << err;
  EXPECT_EQ(requeues(), "requeue 77_1\n") << err;
  EXPECT_NE(err.find("shard 1/3, run 1"), std::string::npos) << err;
  EXPECT_NE(err.find("requeued; the next run continues with --resume"), std::string::npos) << err;
  EXPECT_EQ(chunk_files("out/shard-1"), 2);

  // The requeued run stopped before any new chunk: a requeue would stop there again.
  std::tie(code, err) = task(1, {"--stop-after-devices", "0"}, "run2");
  EXPECT_EQ(code, 5) << err;
  EXPECT_EQ(requeues(), "requeue 77_1\n") << err;
  EXPECT_NE(err.find("before completing a chunk in this run (2 record files): not requeued"), std::string::npos)
      << err;

  // A bad flag fails the task; it is not requeued (it would fail again).
  std::tie(code, err) = task(1, {"--no-such-flag"}, "run3");
  EXPECT_EQ(code, 2) << err;
  EXPECT_NE(err.find("r2r-sim exited 2: failed, not requeued"), std::string::npos) << err;

  // Progress (chunk 1 of r2r_im), but requeued as often as allowed already.
  std::tie(code, err) = task(3, {"--stop-after-devices", "2"}, "run4", "3");
  EXPECT_EQ(code, 5) << err;
  EXPECT_NE(err.find("interrupted after 3 requeues (3 record files): not requeued again"), std::string::npos) << err;
  EXPECT_EQ(requeues(), "requeue 77_1\n");

  // The rest of the shard: complete, exit 0, no requeue.
  std::tie(code, err) = task(2, {}, "run5");
  EXPECT_EQ(code, 0) << err;
  EXPECT_NE(err.find("complete, 6 record files"), std::string::npos) << err;
  EXPECT_EQ(requeues(), "requeue 77_1\n");
  EXPECT_TRUE(complete("out/shard-1"));
}

TEST_F(ArrayScript, ForwardsTheBatchShellsSigterm) {
  // --signal=B:TERM reaches the batch shell alone; scancel --signal=TERM --full reaches the shell and r2r-sim.
  for (const bool full : {false, true}) {
    const std::string name = full ? "full" : "batch";
    fs::remove_all(tmp_ / "out");
    fs::remove(tmp_ / "scontrol.log");
    Process p;
    start(&p, name, script_argv(0, {"--hold-after-devices", "2"}));
    ASSERT_TRUE(wait_until([&] { return p.err().find("holding after 2 work units") != std::string::npos; }, kHang))
        << p.err();
    if (full) {
      const std::string children = read_text("/proc/" + std::to_string(p.pid()) + "/task/" +
                                             std::to_string(p.pid()) + "/children");
      ASSERT_FALSE(children.empty());
      ::kill(std::stoi(children), SIGTERM);
    }
    p.signal(SIGTERM);
    EXPECT_EQ(p.wait(kHang), 5) << name << ": " << p.err();
    EXPECT_EQ(requeues(), "requeue 77_1\n") << name << ": " << p.err();
    EXPECT_EQ(chunk_files("out/shard-1"), 2) << name;
  }
}

}  // namespace
