// The Monte Carlo of case study §9 on one machine: a std::thread pool over work units (one device × one
// strategy), records stored by device index (never accumulated in completion order, so the results are the same
// bits for any thread count), and a record file per strategy and checkpoint chunk written as soon as the chunk is
// complete, so that an interrupted run resumes where it stopped with identical results. With keep_records off the
// records are streamed: only the chunks in flight are in memory, and the summary reads the files back
// (montecarlo_summary.hpp), so that memory does not grow with N.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"
#include "r2r/experiment/device_record.hpp"
#include "r2r/experiment/montecarlo_plan.hpp"
#include "r2r/experiment/montecarlo_settings.hpp"

namespace r2r {

// A strategy ready to run: what to create, its plugin, its record layout and its run fingerprint.
struct RunnerStrategy {
  ExperimentStrategy strategy;
  StrategyPlugin plugin;
  RecordLayout layout;
  std::uint64_t fingerprint = 0;
};

// The records of one strategy, indexed by device: devices[i] is device i (empty vectors while absent). Streamed
// records stay in their files: present[i] says that one of `files` holds device i, devices[i] is then empty.
struct StrategyRecords {
  std::vector<DeviceRecord> devices;
  std::vector<std::uint8_t> present;  // 1 when device i's complete record is in devices[i] or in one of `files`
  bool streamed = false;              // the records are in `files`, not in `devices`
  std::vector<std::filesystem::path> files;  // the chunk files holding the records (streamed only)
  std::uint64_t count_present() const;
};

struct RunProgress {
  std::int64_t operations_done = 0;   // in this invocation
  std::int64_t operations_total = 0;  // to do in this invocation (resumed chunks excluded)
  std::uint64_t units_done = 0;
  std::uint64_t units_total = 0;
  double elapsed_s = 0.0;
};

struct RunnerOptions {
  MonteCarloSettings settings;          // N, K, S, chunk size
  Shard shard;                          // which devices this process runs
  int threads = 1;
  std::filesystem::path records_dir;    // <records_dir>/<label>/chunk-*.rec
  bool resume = false;                  // reuse complete chunk files; without it, existing ones are an error
  bool keep_records = true;             // false: stream (records freed once their chunk file is written)
  int lanes = 1;                        // devices of one chunk simulated together (simulate_devices); 1: alone
  std::int64_t stop_after_units = -1;   // test hook: dispatch only this many units, then stop as if interrupted
  const std::atomic<bool>* interrupt = nullptr;      // set (e.g. by SIGINT): finish in-flight units, then stop
  std::function<void(const RunProgress&)> progress;  // called on the calling thread, every progress_period_s
  double progress_period_s = 0.5;
};

struct RunnerOutcome {
  enum class Failure {
    none,
    records,     // an existing record file is corrupt, foreign, or there without --resume
    io,          // a record file or directory could not be written
    simulation,  // a strategy could not be created or failed, or the plant refused a profile
  };
  bool complete = false;        // every unit of the shard is recorded
  bool interrupted = false;     // stopped by `interrupt` or the test hook
  Failure failure = Failure::none;
  std::string error;            // what failed (the run stopped); "" when failure == none
  std::uint64_t units_run = 0;
  std::uint64_t units_resumed = 0;
  std::uint64_t chunks_written = 0;
  std::int64_t operations_run = 0;
  double seconds = 0.0;
};

// Runs (or resumes) the shard's units of every strategy into *records (one StrategyRecords per strategy, sized
// N; streamed when !keep_records). Complete chunks found in records_dir are loaded (resume) after checking that
// each belongs to this run (fingerprint, label, chunk, shard, layout, devices): a corrupt or foreign file is an
// error naming it.
RunnerOutcome run_montecarlo(const Config& config, const std::vector<RunnerStrategy>& strategies,
                             const RunnerOptions& options, std::vector<StrategyRecords>* records);

// Loads the chunk file `file` of `strategy` into *records after the same checks, for merge: any shard of the
// same run is accepted, and a device already present is an error (two shards overlap). When records->streamed
// only the file and its devices are noted.
std::string load_chunk_into(const std::filesystem::path& file, const RunnerStrategy& strategy,
                            const MonteCarloSettings& settings, StrategyRecords* records);

}  // namespace r2r
