// r2r-sim merge of robustness sweep shards: every cell's records from every shard directory, checked as merge
// checks a Monte Carlo's, then the results a single run writes, byte for byte.
#include "robustness_merge.hpp"

#include <algorithm>
#include <cstdio>
#include <thread>

#include "r2r/experiment/record_store.hpp"
#include "robustness_output.hpp"

namespace r2r::sim {

namespace {

// The chunk files of one cell's strategy in one shard directory, by name.
Status chunk_files(const std::filesystem::path& records_dir, std::vector<std::filesystem::path>* out) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(records_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("chunk-", 0) == 0 && name.size() > 4 && name.compare(name.size() - 4, 4, ".rec") == 0)
      out->push_back(entry.path());
  }
  if (ec) return fail(ExitCode::bad_input, "cannot list " + records_dir.string() + ": " + ec.message());
  std::sort(out->begin(), out->end());
  return ok_status();
}

}  // namespace

Status run_robustness_merge(const std::vector<std::string>& dirs, const std::string& out_dir, int threads_flag,
                            bool plot) {
  SweepJob job;
  std::vector<Shard> shards(dirs.size());
  std::vector<bool> complete(dirs.size());
  std::string fingerprint;
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    SweepJob other;
    std::string f;
    bool c = false;
    if (Status s = read_sweep_manifest(dirs[d], &other, &shards[d], &c, &f); !s.ok()) return s;
    complete[d] = c;
    if (d == 0) {
      job = std::move(other);
      fingerprint = f;
      if (f != hex64(plan_fingerprint(job)))
        return fail(ExitCode::bad_input, dirs[d] + "/manifest.json: its plan fingerprint " + f +
                                             " is not its cells' (written by another version of r2r-sim?)");
    } else if (f != fingerprint) {
      return fail(ExitCode::bad_input, dirs[d] + " belongs to another sweep than " + dirs[0] +
                                           " (the plans' fingerprints differ: config, plugin versions, N, K or S)");
    }
  }
  // An incomplete shard (interrupted or still running) makes the set incomplete whatever its records say: exit 5
  // before reading them, naming it.
  std::string incomplete;
  for (std::size_t d = 0; d < dirs.size(); ++d)
    if (!complete[d]) incomplete += "\n  " + dirs[d] + " (shard " + shards[d].str() + "): not complete";
  if (!incomplete.empty())
    return fail(ExitCode::incomplete, "incomplete set: a sweep shard is not complete (interrupted, or still running):" +
                                          incomplete + "\ncontinue it with the same 'r2r-sim robustness ... --shard k/n "
                                          "--resume' (a requeued task of scripts/r2r-sim-array.sbatch does so), then "
                                          "merge again; nothing written");
  const int threads =
      threads_flag > 0 ? threads_flag : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<CellResult> results;
  for (std::size_t c = 0; c < job.cells.size(); ++c) {
    const RunnerStrategy& strategy = job.cells[c].strategies[0];
    const MonteCarloSettings& settings = job.cells[c].settings;
    StrategyRecords records;
    records.devices.resize(static_cast<std::size_t>(settings.devices));
    records.present.assign(static_cast<std::size_t>(settings.devices), 0);
    for (const std::string& d : dirs) {
      const std::filesystem::path cdir = cell_dir(d, job.plan.cells[c]);
      std::vector<std::filesystem::path> files;
      if (Status s = chunk_files(cdir / kRecordsDir / strategy.strategy.label, &files); !s.ok()) return s;
      for (const auto& f : files)
        if (std::string e = load_chunk_into(f, strategy, settings, &records); !e.empty())
          return fail(ExitCode::bad_input, e);
    }
    if (const std::uint64_t have = records.count_present(); have != settings.devices)
      return fail(ExitCode::bad_input, "cell " + job.plan.cells[c].name + ": " + std::to_string(have) + " of " +
                                           std::to_string(settings.devices) +
                                           " devices recorded in the directories given (a shard directory not given?); "
                                           "nothing written");
    results.push_back(summarise_cell(job, c, records, threads));
  }
  std::string headline;
  if (Status s = write_sweep_outputs(job, results, out_dir, {threads, plot}, &headline); !s.ok()) return s;
  std::printf("merge: %zu sweep directories, %zu cells; %s; wrote %s/report.md\n", dirs.size(), job.cells.size(),
              headline.c_str(), out_dir.c_str());
  return ok_status();
}

}  // namespace r2r::sim
