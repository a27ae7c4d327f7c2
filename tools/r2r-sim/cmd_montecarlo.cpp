// r2r-sim montecarlo: the case study's Monte Carlo (§8, §9): N devices × K operations for each strategy, in
// parallel, with checkpoints, resume, shards, and the result directory of montecarlo_output.hpp.
#include <atomic>
#include <cstdio>
#include <memory>
#include <thread>

#include "cli_values.hpp"
#include "command.hpp"
#include "interrupt.hpp"
#include "montecarlo_job.hpp"
#include "montecarlo_output.hpp"
#include "montecarlo_selection.hpp"
#include "progress_meter.hpp"
#include "r2r/experiment/record_store.hpp"
#include "r2r/plant/relay_batch.hpp"

namespace r2r::sim {

namespace {

struct MonteCarloOptions {
  std::string config_path, out_dir, devices, operations, threads, seed, shard, device_index;
  CLI::Option *devices_opt = nullptr, *operations_opt = nullptr, *threads_opt = nullptr, *seed_opt = nullptr,
              *shard_opt = nullptr, *device_index_opt = nullptr;
  bool resume = false;
  bool progress = false;
  bool no_plot = false;
  std::int64_t stop_after_devices = -1;  // hidden test hooks
  std::int64_t hold_after_devices = -1;
  std::size_t summary_memory = kSummaryMemoryBudget;  // hidden: bytes of records the summary holds at once
  int lanes = RelayBatch::kLanes;
};

const char* kFooter =
    "Reads:\n"
    "  the config FILE: timeline, mapping, supply, pull_in, actuation, plant (integrator, effects), the strategies\n"
    "  ('strategies:' list; default R2R-IM nelder_mead and R2R-DM r2r_dm) and the 'montecarlo' section (devices,\n"
    "  operations, seed, chunk_devices, threads, labels; docs/config.md). The flags override the section.\n"
    "Does:\n"
    "  device i = device_rho(S, i) (i = 0..N-1), noise keyed by (S, i, operation); each strategy adapts on each\n"
    "  device for K operations (case study sections 7-9). Work units (one device x one strategy) run on T threads;\n"
    "  results are stored by device index, so they are identical for any T. Every complete chunk of chunk_devices\n"
    "  devices is written to DIR/records/<label>/chunk-*.rec at once (checksummed, atomic): an interrupted run\n"
    "  (Ctrl-C, SIGTERM: exit 5) continues with --resume and gives identical results.\n"
    "Writes into DIR (created when missing):\n"
    "  <label>/percentiles.csv  per operation k: p10..p90 of v_c [m/s], v_c_rel (v_c / the device's own\n"
    "                           uncontrolled rated-voltage v_c), t_c_error, t_near_error [s], nrmse_z, J [A^2*s],\n"
    "                           theta<j>_ratio (theta-hat_j / theta_j,true); not_closed, failures, fallbacks, clipped\n"
    "  <label>/worst.csv        z(t), z_ref(t) at operation K of the worst devices: columns criterion (nrmse_z,\n"
    "                           t_c_error), device, value (NRMSE_z, |t_c - t_ref| [s]), t [s], z_ref, z [m]\n"
    "  figures/fig_*.png|svg    (a) v_c, (b) NRMSE_z, (c) t_c - t_ref, (d) worst z(t), (e) theta ratios, one\n"
    "                           fig_e_theta_<label> per strategy (gnuplot; skipped with a warning when gnuplot is\n"
    "                           missing, or with --no-plot)\n"
    "  sensitivity.csv|md, summary.json, report.md (last), manifest.json, records/\n"
    "  With --shard k/n only devices i = k (mod n) are run and only records/ and manifest.json are written:\n"
    "  combine the shard directories with 'r2r-sim merge'.\n"
    "  With --device-index i,j only those devices are run; the files describe them (N in the titles and\n"
    "  summary.json is theirs), records/<label>/selection.rec holds their records ('r2r-sim export').\n"
    "  'r2r-sim export DIR' writes the per-device, per-operation records as HDF5 or CSV.\n\n";

const char* kExitCodes =
    "Exit codes:\n"
    "  0    complete: every device of the run (of the shard with --shard) is recorded and manifest.json says\n"
    "       \"complete\": true; a run without --shard also wrote its results (figures skipped with a warning when\n"
    "       gnuplot is missing)\n"
    "  1    internal error: a strategy could not be created or failed on a device, or the simulator refused a\n"
    "       profile (named)\n"
    "  2    bad input: a flag, the config file (file:line and key), a strategy that cannot be found or created, a\n"
    "       record file that is corrupt or of another run, records of an earlier run without --resume, a\n"
    "       manifest of another run with --resume; nothing is run\n"
    "  3    infeasible: the sensitivity table at the nominal theta cannot be computed (records are kept)\n"
    "  4    I/O error: a record, manifest or result file could not be written (named)\n"
    "  5    incomplete: interrupted by SIGINT or SIGTERM: the devices in flight were finished, every complete\n"
    "       chunk is on disk, manifest.json says \"complete\": false; the same command with --resume continues\n"
    "       (scripts/r2r-sim-array.sbatch requeues a Slurm task that exits so; docs/cluster.md)\n"
    "  130  stopped at once by a SIGINT after the first SIGINT/SIGTERM: complete chunks are on disk, --resume\n"
    "       continues (a repeated SIGTERM only repeats the request)\n";

Status parse_overrides(const MonteCarloOptions& o, MonteCarloSettings* s) {
  auto u64 = [](const CLI::Option* opt, const std::string& text, const char* flag, std::uint64_t* out) -> Status {
    if (opt->count() == 0) return ok_status();
    if (!parse_uint64(text, out)) return fail(ExitCode::bad_input, std::string(flag) + ": '" + text + "' is not a non-negative integer");
    return ok_status();
  };
  std::uint64_t operations = static_cast<std::uint64_t>(s->operations), threads = static_cast<std::uint64_t>(s->threads);
  if (Status st = u64(o.devices_opt, o.devices, "--devices", &s->devices); !st.ok()) return st;
  if (Status st = u64(o.operations_opt, o.operations, "--operations", &operations); !st.ok()) return st;
  if (Status st = u64(o.threads_opt, o.threads, "--threads", &threads); !st.ok()) return st;
  if (Status st = u64(o.seed_opt, o.seed, "--seed", &s->seed); !st.ok()) return st;
  if (operations > 1000000 || threads > 4096) return fail(ExitCode::bad_input, "--operations or --threads: too large");
  s->operations = static_cast<int>(operations);
  s->threads = static_cast<int>(threads);
  return check_settings(*s, "montecarlo settings (config section and flags)");
}

// With --resume, the manifest already in DIR must describe the same run.
Status check_resumed_manifest(const std::filesystem::path& dir, const MonteCarloJob& job, const Shard& shard) {
  std::string text;
  if (!read_whole_file(dir / kManifestName, &text).empty()) return ok_status();  // nothing to compare
  try {
    const nlohmann::json m = nlohmann::json::parse(text);
    if (m.at("shard").get<std::string>() != shard.str())
      return fail(ExitCode::bad_input, (dir / kManifestName).string() + ": written by shard " +
                                           m.at("shard").get<std::string>() + ", this run is shard " + shard.str());
    for (const RunnerStrategy& r : job.strategies) {
      bool same = false;
      for (const auto& s : m.at("strategies"))
        same = same || (s.at("label") == r.strategy.label && s.at("fingerprint") == hex64(r.fingerprint));
      if (!same)
        return fail(ExitCode::bad_input, (dir / kManifestName).string() + ": strategy '" + r.strategy.label +
                                             "' was run with another config, plugin version or N/K/S/chunk size; "
                                             "--resume continues the same run only (choose another --out)");
    }
  } catch (const nlohmann::json::exception& e) {
    return fail(ExitCode::bad_input, (dir / kManifestName).string() + ": not a valid manifest: " + e.what());
  }
  return ok_status();
}

Status run_montecarlo_command(const MonteCarloOptions& o) {
  MonteCarloJob job;
  if (Status s = load_job_config(o.config_path, &job); !s.ok()) return s;
  if (Status s = parse_overrides(o, &job.settings); !s.ok()) return s;
  Shard shard;
  if (o.shard_opt->count() > 0)
    if (std::string e = parse_shard(o.shard, &shard); !e.empty()) return fail(ExitCode::bad_input, e);
  if (Status s = prepare_strategies(&job); !s.ok()) return s;
  if (o.device_index_opt->count() > 0) {  // checked before DIR is touched
    if (o.resume || o.shard_opt->count() > 0)
      return fail(ExitCode::bad_input, "--device-index runs a few devices at once: no --resume, no --shard");
    if (Status s = parse_device_index(o.device_index, job.settings.devices, &job.device_index); !s.ok()) return s;
  }

  const std::filesystem::path dir(o.out_dir);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return fail(ExitCode::io_error, "cannot create output directory " + dir.string() + ": " + ec.message());
  if (o.resume)
    if (Status s = check_resumed_manifest(dir, job, shard); !s.ok()) return s;

  const int threads = job.settings.threads > 0
                          ? job.settings.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (o.device_index_opt->count() > 0)
    return run_device_selection(job, dir, {threads, o.progress || ProgressMeter::stderr_is_tty(), !o.no_plot});
  RunnerOptions ro;
  ro.settings = job.settings;
  ro.shard = shard;
  ro.threads = threads;
  ro.records_dir = dir / kRecordsDir;
  ro.resume = o.resume;
  ro.keep_records = false;  // streamed: the summary reads the chunk files back
  ro.lanes = o.lanes;
  ro.stop_after_units = o.stop_after_devices;
  const bool hold = o.hold_after_devices >= 0 && no_records_yet(ro.records_dir);
  if (hold) ro.stop_after_units = o.hold_after_devices;
  ro.interrupt = &interrupt_flag();
  ProgressMeter meter("montecarlo", o.progress || ProgressMeter::stderr_is_tty());
  ro.progress = [&meter](const RunProgress& p) { meter.update(p); };

  // The manifest first (not complete), so that a shard directory always says what it belongs to.
  if (!(o.resume && std::filesystem::exists(dir / kManifestName, ec)))
    if (Status s = write_manifest(dir, manifest_json(job, shard, false, 0.0, 0, threads)); !s.ok()) return s;

  std::vector<StrategyRecords> records;
  RunnerOutcome outcome;
  {
    SignalGuard guard;  // clears the flag
    outcome = run_montecarlo(job.config, job.strategies, ro, &records);
    if (hold && outcome.interrupted) {
      std::fprintf(stderr, "montecarlo: holding after %lld work units until SIGINT or SIGTERM (test hook)\n",
                   static_cast<long long>(o.hold_after_devices));
      std::fflush(stderr);
      wait_for_interrupt();
    }
  }
  meter.finish();
  const double ops_per_s = outcome.seconds > 0 ? static_cast<double>(outcome.operations_run) / outcome.seconds : 0.0;
  std::printf("montecarlo: %llu units run, %llu resumed, %lld operations in %s s: %s ops/s (%s per thread, %d threads)\n",
              static_cast<unsigned long long>(outcome.units_run), static_cast<unsigned long long>(outcome.units_resumed),
              static_cast<long long>(outcome.operations_run), format_short(outcome.seconds).c_str(),
              format_short(ops_per_s).c_str(), format_short(ops_per_s / threads).c_str(), threads);
  std::fflush(stdout);
  switch (outcome.failure) {
    case RunnerOutcome::Failure::none: break;
    case RunnerOutcome::Failure::records: return fail(ExitCode::bad_input, outcome.error);
    case RunnerOutcome::Failure::io: return fail(ExitCode::io_error, outcome.error);
    case RunnerOutcome::Failure::simulation: return fail(ExitCode::internal, outcome.error);
  }
  if (!outcome.complete)
    return fail(ExitCode::incomplete, "interrupted: " + std::to_string(outcome.chunks_written) +
                                           " chunk files written in this run are kept in " + ro.records_dir.string() +
                                           "; run the same command with --resume to continue");
  if (Status s = write_manifest(dir, manifest_json(job, shard, true, outcome.seconds, outcome.operations_run, threads));
      !s.ok())
    return s;
  if (shard.count > 1) {
    std::printf("montecarlo: shard %s complete; combine the shard directories with: r2r-sim merge --out OUT DIR...\n",
                shard.str().c_str());
    return ok_status();
  }
  std::string headline;
  OutputOptions out;
  out.threads = threads;
  out.plot = !o.no_plot;
  out.memory_budget = o.summary_memory;
  if (Status s = write_montecarlo_outputs(job, records, dir, out, &headline); !s.ok()) return s;
  std::printf("montecarlo: %s; wrote %s/report.md\n", headline.c_str(), dir.string().c_str());
  return ok_status();
}

}  // namespace

Registration register_montecarlo(CLI::App& app) {
  auto o = std::make_shared<MonteCarloOptions>();
  CLI::App* cmd = app.add_subcommand("montecarlo", "The case study's Monte Carlo: N devices x K operations per "
                                                   "strategy, percentiles, figures, sensitivity table, report.");
  cmd->add_option("--config", o->config_path, "YAML config file (see docs/config.md).")->required()->type_name("FILE");
  cmd->add_option("--out", o->out_dir, "Output directory (created when missing).")->required()->type_name("DIR");
  o->devices_opt = cmd->add_option("--devices", o->devices, "N, overriding montecarlo.devices.")->type_name("N");
  o->operations_opt =
      cmd->add_option("--operations", o->operations, "K, overriding montecarlo.operations.")->type_name("K");
  o->threads_opt = cmd->add_option("--threads", o->threads, "Worker threads (0: every core), overriding "
                                                            "montecarlo.threads. Results do not depend on it.")
                       ->type_name("T");
  o->seed_opt = cmd->add_option("--seed", o->seed, "S, overriding montecarlo.seed.")->type_name("S");
  o->shard_opt = cmd->add_option("--shard", o->shard, "Run only devices i = k (mod n) and write their records "
                                                      "(for a cluster; combine with 'r2r-sim merge').")
                     ->type_name("k/n");
  o->device_index_opt =
      cmd->add_option("--device-index", o->device_index,
                      "Run only these devices of the N (e.g. the worst ones of a large run): their records are the "
                      "full run's, bit for bit; the results describe just them.")
          ->type_name("i[,j...]");
  cmd->add_option("--lanes", o->lanes, "Devices of a chunk simulated together on one thread, their plants in "
                                      "lock-step (1: one at a time). Results do not depend on it.")
      ->check(CLI::Range(1, 64))
      ->type_name("L");
  cmd->add_flag("--resume", o->resume, "Continue the run in DIR: complete chunk files are loaded (after checking "
                                       "that they belong to this run), the rest is run.");
  cmd->add_flag("--progress", o->progress, "Draw the progress bar even when stderr is not a terminal.");
  cmd->add_flag("--no-plot", o->no_plot, "Do not write the figures.");
  // Test hooks: stop after dispatching M work units, as an interrupt would; or, in a run that finds no record
  // file to resume, run M work units and then wait for SIGINT/SIGTERM (a task that is certainly mid-run when the
  // cluster test signals it, and completes when requeued).
  cmd->add_option("--stop-after-devices", o->stop_after_devices)->group("");
  cmd->add_option("--hold-after-devices", o->hold_after_devices)->group("");
  // Test hook: the summary's memory budget in bytes (smaller: more passes over the record files, same bytes).
  cmd->add_option("--summary-memory", o->summary_memory)->group("");
  cmd->footer(std::string(kFooter) + kExitCodes + common_conventions());
  return {cmd, [o] { return run_montecarlo_command(*o); }};
}

}  // namespace r2r::sim
