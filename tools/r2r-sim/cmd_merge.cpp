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

namespace r2r::sim {

namespace {

struct MergeOptions {
  std::vector<std::string> dirs;
  std::string out_dir;
  int threads = 0;
  bool no_plot = false;
};

const char* kFooter =
    "Reads:\n"
    "  every DIR written by 'r2r-sim montecarlo' (usually with --shard k/n): DIR/manifest.json (config text,\n"
    "  settings, strategy fingerprints) and DIR/records/<label>/chunk-*.rec. No plugin is loaded.\n"
    "Checks:\n"
    "  every manifest describes the same run (same fingerprints, N, K, S, chunk size); every record file belongs\n"
    "  to it (fingerprint, label, layout, checksum); every device 0..N-1 is recorded exactly once per strategy.\n"
    "Writes into OUT:\n"
    "  what 'r2r-sim montecarlo' writes for a single run (percentiles, figures, sensitivity, report.md), identical\n"
    "  to that run's files. The records stay where they are.\n\n";

Status run_merge(const MergeOptions& o) {
  if (o.dirs.empty()) return fail(ExitCode::bad_input, "no shard directories given");
  MonteCarloJob job;
  std::vector<StrategyRecords> records;
  for (std::size_t d = 0; d < o.dirs.size(); ++d) {
    MonteCarloJob other;
    Shard shard;
    bool complete = false;
    if (Status s = read_manifest(o.dirs[d], &other, &shard, &complete); !s.ok()) return s;
    if (!complete)
      std::fprintf(stderr, "r2r-sim merge: warning: %s: shard %s is not complete; its complete chunks are used\n",
                   o.dirs[d].c_str(), shard.str().c_str());
    if (d == 0) {
      job = std::move(other);
      records.assign(job.strategies.size(), {});
      for (StrategyRecords& r : records) {
        r.devices.resize(static_cast<std::size_t>(job.settings.devices));
        r.present.assign(static_cast<std::size_t>(job.settings.devices), 0);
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
    for (std::size_t s = 0; s < job.strategies.size(); ++s) {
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
    }
  }
  for (std::size_t s = 0; s < job.strategies.size(); ++s) {
    const std::uint64_t have = records[s].count_present();
    if (have == job.settings.devices) continue;
    std::string missing;
    int listed = 0;
    for (std::size_t i = 0; i < records[s].present.size() && listed < 5; ++i)
      if (records[s].present[i] == 0) missing += (listed++ ? ", " : "") + std::to_string(i);
    return fail(ExitCode::bad_input, "strategy '" + job.strategies[s].strategy.label + "': " + std::to_string(have) +
                                         " of " + std::to_string(job.settings.devices) +
                                         " devices recorded; missing e.g. " + missing +
                                         " (a shard directory not given, or a shard not finished)");
  }
  const int threads = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string headline;
  if (Status s = write_montecarlo_outputs(job, records, o.out_dir, {threads, !o.no_plot}, &headline); !s.ok()) return s;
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
  cmd->footer(std::string(kFooter) + common_footer());
  return {cmd, [o] { return run_merge(*o); }};
}

}  // namespace r2r::sim
