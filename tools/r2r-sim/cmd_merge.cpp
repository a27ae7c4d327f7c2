// r2r-sim merge: combines the record files of montecarlo shards (--shard k/n, possibly on many machines) into the
// result directory a single run would have written, byte for byte.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <thread>

#include "cli_values.hpp"
#include "command.hpp"
#include "montecarlo_job.hpp"
#include "montecarlo_output.hpp"
#include "robustness_job.hpp"
#include "robustness_merge.hpp"

namespace r2r::sim {

namespace {

struct MergeOptions {
  std::vector<std::string> dirs;
  std::string out_dir;
  int threads = 0;
  bool no_plot = false;
  std::size_t summary_memory = kSummaryMemoryBudget;  // hidden: bytes of records the summary holds at once
};

const char* kFooter =
    "Reads:\n"
    "  every DIR written by 'r2r-sim montecarlo' (usually with --shard k/n): DIR/manifest.json (config text,\n"
    "  settings, strategy fingerprints) and DIR/records/<label>/chunk-*.rec. No plugin is loaded.\n"
    "  Or every DIR written by 'r2r-sim robustness --shard k/n' (a sweep: DIR/manifest.json and the records of\n"
    "  every cell under DIR/cells/): then OUT gets what a single run of the sweep writes, byte for byte.\n"
    "Checks:\n"
    "  every manifest describes the same run (same fingerprints, N, K, S, chunk size); every record file belongs\n"
    "  to it (fingerprint, label, layout, checksum); every device 0..N-1 is recorded exactly once per strategy.\n"
    "  A set with devices missing is refused whole, naming the shards not given and those whose manifest says\n"
    "  they are not complete (interrupted, or still running) with how many of their devices are recorded.\n"
    "Writes into OUT:\n"
    "  what 'r2r-sim montecarlo' writes for a single run (percentiles, figures, sensitivity, report.md), identical\n"
    "  to that run's files. The records stay where they are.\n\n";

const char* kExitCodes =
    "Exit codes:\n"
    "  0  merged: OUT holds the single run's results (figures skipped with a warning when gnuplot is missing)\n"
    "  1  internal error (a record set that passed the checks cannot be summarised; named)\n"
    "  2  bad input: no DIR, a DIR without a valid manifest, DIRs of different runs, a record file that is corrupt,\n"
    "     foreign or overlapping another (named), devices missing while every given shard is complete (a shard\n"
    "     directory not given: the shards are named); nothing is written\n"
    "  3  infeasible: the sensitivity table at the nominal theta cannot be computed\n"
    "  4  I/O error: a result file could not be written (named)\n"
    "  5  incomplete set: devices are missing and a given shard is not complete (interrupted, or still running):\n"
    "     it is named; resume it ('r2r-sim montecarlo ... --resume'), then merge again; nothing is written\n";

// What one shard directory contributed.
struct ShardDir {
  Shard shard;
  bool complete = false;                // its manifest's "complete"
  std::vector<std::uint64_t> recorded;  // devices loaded from it, per strategy
};

// How many of devices 0..N-1 shard k/n runs.
std::uint64_t shard_devices(std::uint64_t n_devices, const Shard& shard) {
  return n_devices > shard.index ? (n_devices - shard.index - 1) / shard.count + 1 : 0;
}

// Devices are missing: exit 5 when a given shard is not complete (interrupted or still running: resume it, merge
// again), else exit 2 (a shard directory was not given), naming the shards either way.
Status missing_devices(const MergeOptions& o, const MonteCarloJob& job, const std::vector<StrategyRecords>& records,
                       const std::vector<ShardDir>& dirs) {
  std::string message;
  for (std::size_t s = 0; s < job.strategies.size(); ++s) {
    const std::uint64_t have = records[s].count_present();
    if (have == job.settings.devices) continue;
    int listed = 0;
    std::string some;
    for (std::size_t i = 0; i < records[s].present.size() && listed < 5; ++i)
      if (records[s].present[i] == 0) some += (listed++ ? ", " : "") + std::to_string(i);
    message += "strategy '" + job.strategies[s].strategy.label + "': " + std::to_string(have) + " of " +
               std::to_string(job.settings.devices) + " devices recorded; missing e.g. " + some + "\n";
  }
  // With one shard count n throughout, the shards 0..n-1 that no directory is.
  std::string not_given;
  bool one_count = true;
  for (const ShardDir& d : dirs) one_count = one_count && d.shard.count == dirs[0].shard.count;
  if (one_count)
    for (std::uint64_t k = 0; k < dirs[0].shard.count; ++k) {
      bool given = false;
      for (const ShardDir& d : dirs) given = given || d.shard.index == k;
      if (!given) not_given += (not_given.empty() ? "" : ", ") + Shard{k, dirs[0].shard.count}.str();
    }
  if (!not_given.empty()) message += "shards not given: " + not_given + "\n";
  std::string incomplete;
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    if (dirs[d].complete) continue;
    incomplete += "\n  " + o.dirs[d] + " (shard " + dirs[d].shard.str() + "): not complete;";
    for (std::size_t s = 0; s < job.strategies.size(); ++s)
      incomplete += (s ? ", " : " ") + std::to_string(dirs[d].recorded[s]) + " of " +
                    std::to_string(shard_devices(job.settings.devices, dirs[d].shard)) + " devices of '" +
                    job.strategies[s].strategy.label + "'";
    incomplete += " recorded";
  }
  if (incomplete.empty()) return fail(ExitCode::bad_input, message + "a shard directory not given? nothing written");
  return fail(ExitCode::incomplete,
              message + "incomplete set: a shard is not complete (interrupted, or still running):" + incomplete +
                  "\ncontinue it with the same 'r2r-sim montecarlo ... --shard k/n --resume' (a requeued task of "
                  "scripts/r2r-sim-array.sbatch does so), then merge again; nothing written");
}

Status run_merge(const MergeOptions& o) {
  if (o.dirs.empty()) return fail(ExitCode::bad_input, "no shard directories given");
  if (is_sweep_dir(o.dirs.front())) return run_robustness_merge(o.dirs, o.out_dir, o.threads, !o.no_plot);
  MonteCarloJob job;
  std::vector<StrategyRecords> records;
  std::vector<ShardDir> dirs(o.dirs.size());
  for (std::size_t d = 0; d < o.dirs.size(); ++d) {
    MonteCarloJob other;
    if (Status s = read_manifest(o.dirs[d], &other, &dirs[d].shard, &dirs[d].complete); !s.ok()) return s;
    if (d == 0) {
      job = std::move(other);
      records.assign(job.strategies.size(), {});
      for (StrategyRecords& r : records) {
        r.devices.resize(static_cast<std::size_t>(job.settings.devices));
        r.present.assign(static_cast<std::size_t>(job.settings.devices), 0);
        r.streamed = true;  // the records stay in the shards' files; the summary reads them back
      }
    } else {
      bool same = other.strategies.size() == job.strategies.size() && other.settings.devices == job.settings.devices &&
                  other.settings.operations == job.settings.operations;
      for (std::size_t s = 0; same && s < job.strategies.size(); ++s)
        same = other.strategies[s].strategy.label == job.strategies[s].strategy.label &&
               other.strategies[s].fingerprint == job.strategies[s].fingerprint;
      if (!same)
        return fail(ExitCode::bad_input, o.dirs[d] + " belongs to another run than " + o.dirs[0] +
                                             " (strategies, fingerprints, N or K differ)");
    }
    dirs[d].recorded.assign(job.strategies.size(), 0);
    for (std::size_t s = 0; s < job.strategies.size(); ++s) {
      const std::uint64_t before = records[s].count_present();
      const std::filesystem::path rdir = std::filesystem::path(o.dirs[d]) / kRecordsDir / job.strategies[s].strategy.label;
      std::vector<std::filesystem::path> files;
      std::error_code ec;
      for (const auto& entry : std::filesystem::directory_iterator(rdir, ec)) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("chunk-", 0) == 0 && name.size() > 4 && name.compare(name.size() - 4, 4, ".rec") == 0)
          files.push_back(entry.path());
      }
      if (ec) return fail(ExitCode::bad_input, "cannot list " + rdir.string() + ": " + ec.message());
      std::sort(files.begin(), files.end());
      for (const auto& f : files)
        if (std::string e = load_chunk_into(f, job.strategies[s], job.settings, &records[s]); !e.empty())
          return fail(ExitCode::bad_input, e);
      dirs[d].recorded[s] = records[s].count_present() - before;
    }
  }
  for (std::size_t s = 0; s < job.strategies.size(); ++s)
    if (records[s].count_present() != job.settings.devices) return missing_devices(o, job, records, dirs);
  // Every device is recorded, each record checksummed and of this run: a shard stopped between its last chunk and
  // its manifest's update gives the same result.
  for (std::size_t d = 0; d < dirs.size(); ++d)
    if (!dirs[d].complete)
      std::fprintf(stderr, "r2r-sim merge: warning: %s: shard %s is not marked complete, but all its devices are "
                   "recorded\n", o.dirs[d].c_str(), dirs[d].shard.str().c_str());
  const int threads = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string headline;
  OutputOptions out;
  out.threads = threads;
  out.plot = !o.no_plot;
  out.memory_budget = o.summary_memory;
  if (Status s = write_montecarlo_outputs(job, records, o.out_dir, out, &headline); !s.ok()) return s;
  std::printf("merge: %zu directories, %llu devices per strategy; %s; wrote %s/report.md\n", o.dirs.size(),
              static_cast<unsigned long long>(job.settings.devices), headline.c_str(), o.out_dir.c_str());
  return ok_status();
}

}  // namespace

Registration register_merge(CLI::App& app) {
  auto o = std::make_shared<MergeOptions>();
  CLI::App* cmd = app.add_subcommand("merge", "Combine montecarlo shard directories into the outputs of a single "
                                              "run.");
  cmd->add_option("dirs", o->dirs, "Shard output directories of 'r2r-sim montecarlo --shard k/n'.")
      ->required()
      ->type_name("DIR...");
  cmd->add_option("--out", o->out_dir, "Output directory (created when missing).")->required()->type_name("OUT");
  cmd->add_option("--threads", o->threads, "Threads for the percentile tables (0: every core).")->type_name("T");
  cmd->add_flag("--no-plot", o->no_plot, "Do not write the figures.");
  cmd->add_option("--summary-memory", o->summary_memory)->group("");  // test hook, as in montecarlo
  cmd->footer(std::string(kFooter) + kExitCodes + common_conventions());
  return {cmd, [o] { return run_merge(*o); }};
}

}  // namespace r2r::sim
