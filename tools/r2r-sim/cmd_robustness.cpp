// r2r-sim robustness: the robustness sweep of case study §11: a plan of cells (plant × strategy), each an
// ordinary Monte Carlo run by the Monte Carlo runner, with its checkpoints, resume and shards; then the tables,
// figures and report of the whole plan (robustness_output.hpp).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <thread>

#include "cli_values.hpp"
#include "command.hpp"
#include "interrupt.hpp"
#include "progress_meter.hpp"
#include "r2r/experiment/record_store.hpp"
#include "r2r/plant/effects.hpp"
#include "r2r/plant/relay_batch.hpp"
#include "robustness_job.hpp"
#include "robustness_output.hpp"

namespace r2r::sim {

namespace {

struct RobustnessOptions {
  std::string config_path, out_dir, devices, operations, threads, seed, shard;
  CLI::Option *devices_opt = nullptr, *operations_opt = nullptr, *threads_opt = nullptr, *seed_opt = nullptr,
              *shard_opt = nullptr;
  bool resume = false;
  bool progress = false;
  bool no_plot = false;
  bool list = false;
  int lanes = RelayBatch::kLanes;
  std::int64_t stop_after_devices = -1;  // hidden test hooks, as montecarlo's (counted over all cells)
  std::int64_t hold_after_devices = -1;
};

const char* kFooter =
    "Reads:\n"
    "  the config FILE: every section of an ordinary config is the base of every cell (plant, mapping, timeline,\n"
    "  strategy defaults); its 'robustness' section is the plan: devices, operations, seed, chunk_devices,\n"
    "  threads, baseline, effects (each a config key and its magnitudes, or points with their own overlays),\n"
    "  bundles, strategies (each a label, a strategy and optionally its own overlay, N, K and the operations to\n"
    "  read), comparisons (R2R-IM against R2R-DM) and soft_landing (docs/config.md, docs/robustness.md).\n"
    "Does:\n"
    "  composes every cell (base + plant overlay + strategy overlay), validates all of them before any work (a\n"
    "  problem is reported at the line of FILE that caused it), creates each cell's strategy once, then runs the\n"
    "  cells one after the other, each as 'r2r-sim montecarlo' would: devices 0..N-1 of seed S (the same in every\n"
    "  cell), work units on T threads, complete chunks written to DIR/cells/<plant>/<strategy>/records/ at once.\n"
    "  An interrupted sweep (Ctrl-C, SIGTERM: exit 5) continues with --resume and gives identical results.\n"
    "Writes into DIR (created when missing):\n"
    "  manifest.json                       the sweep (config text, overrides, shard, cells, complete)\n"
    "  cells/<plant>/<strategy>/           each cell's Monte Carlo: manifest.json, records/, percentiles.csv\n"
    "  cells.csv                           per cell and operation read k: p10/p50/p90 of v_c_rel (v_c over the\n"
    "                                      device's own 30 V v_c), nrmse_z, t_c_error, t_near_error [s], J [A^2*s];\n"
    "                                      J_noise (the noise floor of section 11), J p50 / J_noise, not_closed,\n"
    "                                      failures, fallbacks, clipped, theta<j>_ratio_p50; the plant description\n"
    "  effects/<effect>/*.csv, bundles/*.csv   the figures' data\n"
    "  figures/effect_<effect>.png|svg     p50 and p10-p90 of v_c_rel and NRMSE_z against the magnitude, a panel\n"
    "                                      per strategy; figures/bundle_<bundle>.png|svg (gnuplot; skipped with a\n"
    "                                      warning when gnuplot is missing, or with --no-plot)\n"
    "  summary.json, report.md (last)      every number with its plant; R2R-IM against R2R-DM per magnitude\n"
    "  With --shard k/n only devices i = k (mod n) of every cell are run and only the manifests and records are\n"
    "  written: combine the shard directories with 'r2r-sim merge' (byte-identical to a single run).\n\n";

const char* kExitCodes =
    "Exit codes:\n"
    "  0    complete (with --list: the plan was printed, nothing run or written)\n"
    "  1    internal error: a strategy failed on a device, or the simulator refused a profile (named)\n"
    "  2    bad input: a flag, the config file (file:line, key, value and the allowed range: a magnitude out of\n"
    "       range, a combination the plant or its integrator refuses, a plan without cells), a strategy that\n"
    "       cannot be found or created for a cell, records of an earlier run without --resume, a manifest of\n"
    "       another sweep with --resume, a corrupt or foreign record file; nothing is run, DIR is not created\n"
    "  4    I/O error: a record, manifest or result file could not be written (named)\n"
    "  5    incomplete: interrupted by SIGINT or SIGTERM: the devices in flight were finished, every complete\n"
    "       chunk is on disk, manifest.json says \"complete\": false; the same command with --resume continues\n"
    "       (scripts/r2r-sim-array.sbatch requeues a Slurm task that exits so; docs/cluster.md)\n"
    "  130  stopped at once by a SIGINT after the first SIGINT/SIGTERM: complete chunks are on disk\n";

Status parse_overrides(const RobustnessOptions& o, RobustnessOverrides* ov) {
  auto u64 = [](const CLI::Option* opt, const std::string& text, const char* flag,
                std::optional<std::uint64_t>* out, std::uint64_t max) -> Status {
    if (opt->count() == 0) return ok_status();
    std::uint64_t x = 0;
    if (!parse_uint64(text, &x)) return fail(ExitCode::bad_input, std::string(flag) + ": '" + text + "' is not a non-negative integer");
    if (x > max) return fail(ExitCode::bad_input, std::string(flag) + ": " + text + " is too large");
    *out = x;
    return ok_status();
  };
  std::optional<std::uint64_t> operations, threads;
  if (Status s = u64(o.devices_opt, o.devices, "--devices", &ov->devices, 1ULL << 40); !s.ok()) return s;
  if (Status s = u64(o.operations_opt, o.operations, "--operations", &operations, 1000000); !s.ok()) return s;
  if (Status s = u64(o.threads_opt, o.threads, "--threads", &threads, 4096); !s.ok()) return s;
  if (Status s = u64(o.seed_opt, o.seed, "--seed", &ov->seed, ~0ULL); !s.ok()) return s;
  if (ov->devices && *ov->devices == 0) return fail(ExitCode::bad_input, "--devices: must be at least 1");
  if (operations) {
    if (*operations == 0) return fail(ExitCode::bad_input, "--operations: must be at least 1");
    ov->operations = static_cast<int>(*operations);
  }
  if (threads) ov->threads = static_cast<int>(*threads);
  return ok_status();
}

// With --resume, the manifest already in DIR must describe the same sweep and shard.
Status check_resumed_manifest(const std::filesystem::path& dir, const SweepJob& job, const Shard& shard) {
  std::string text;
  if (!read_whole_file(dir / kManifestName, &text).empty()) return ok_status();  // nothing to compare
  const std::string where = (dir / kManifestName).string() + ": ";
  try {
    const nlohmann::json m = nlohmann::json::parse(text);
    if (m.value("format", "") != kSweepManifestFormat)
      return fail(ExitCode::bad_input, where + "not a robustness sweep's manifest; --resume continues a sweep only");
    if (m.at("shard").get<std::string>() != shard.str())
      return fail(ExitCode::bad_input, where + "written by shard " + m.at("shard").get<std::string>() +
                                           ", this run is shard " + shard.str());
    if (m.at("plan_fingerprint").get<std::string>() != hex64(plan_fingerprint(job)))
      return fail(ExitCode::bad_input, where + "another plan (config, plugin versions, N, K or S differ); --resume "
                                               "continues the same sweep only (choose another --out)");
  } catch (const nlohmann::json::exception& e) {
    return fail(ExitCode::bad_input, where + "not a valid manifest: " + e.what());
  }
  return ok_status();
}

std::uint64_t shard_devices(std::uint64_t n, const Shard& shard) {
  return n > shard.index ? (n - shard.index - 1) / shard.count + 1 : 0;
}

void print_plan(const SweepJob& job) {
  const RobustnessPlan& plan = job.plan;
  std::int64_t operations = 0;
  for (const RobustnessCell& c : plan.cells) operations += static_cast<std::int64_t>(c.settings.devices) * c.settings.operations;
  std::printf("robustness: %zu cells (%zu plants x %zu strategies), N = %llu, S = %llu, %lld operations in all\n",
              plan.cells.size(), plan.points.size(), plan.variants.size(),
              static_cast<unsigned long long>(plan.settings.devices), static_cast<unsigned long long>(plan.settings.seed),
              static_cast<long long>(operations));
  for (std::size_t c = 0; c < plan.cells.size(); ++c) {
    const RobustnessCell& cell = plan.cells[c];
    std::string reads;
    for (int k : cell.reads) reads += (reads.empty() ? "" : ",") + std::to_string(k);
    std::printf("  %-40s K = %-4d read at %-10s %s\n", cell.name.c_str(), cell.settings.operations, reads.c_str(),
                effects_text(cell.config.plant).c_str());
  }
}

Status run_robustness_command(const RobustnessOptions& o) {
  RobustnessOverrides overrides;
  if (Status s = parse_overrides(o, &overrides); !s.ok()) return s;
  SweepJob job;
  if (Status s = load_sweep(o.config_path, overrides, &job); !s.ok()) return s;
  Shard shard;
  if (o.shard_opt->count() > 0)
    if (std::string e = parse_shard(o.shard, &shard); !e.empty()) return fail(ExitCode::bad_input, e);
  if (o.list) {
    print_plan(job);
    return ok_status();
  }
  if (Status s = prepare_sweep(&job); !s.ok()) return s;

  const std::filesystem::path dir(o.out_dir);
  std::error_code ec;
  if (!o.resume && !no_records_yet(dir / kCellsDir))
    return fail(ExitCode::bad_input, "record files of an earlier run exist under " + (dir / kCellsDir).string() +
                                         ": pass --resume to continue that sweep, or choose another --out");
  if (o.resume)
    if (Status s = check_resumed_manifest(dir, job, shard); !s.ok()) return s;
  std::filesystem::create_directories(dir, ec);
  if (ec) return fail(ExitCode::io_error, "cannot create output directory " + dir.string() + ": " + ec.message());

  const int threads = job.plan.settings.threads > 0
                          ? job.plan.settings.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const std::size_t n_cells = job.cells.size();
  std::vector<CellTiming> timings(n_cells);
  // The sweep's manifest first (not complete): a shard directory always says what it belongs to.
  if (!(o.resume && std::filesystem::exists(dir / kManifestName, ec)))
    if (Status s = write_manifest(dir, sweep_manifest_json(job, shard, false, timings, threads)); !s.ok()) return s;

  std::int64_t budget = o.stop_after_devices;  // units left before the test hook stops the sweep
  const bool hold = o.hold_after_devices >= 0 && no_records_yet(dir / kCellsDir);
  if (hold) budget = o.hold_after_devices;

  // Progress over the whole plan: resumed units leave the total as they are found.
  std::int64_t total = 0;
  for (const MonteCarloJob& c : job.cells)
    total += static_cast<std::int64_t>(shard_devices(c.settings.devices, shard)) * c.settings.operations;
  ProgressMeter meter("robustness", o.progress || ProgressMeter::stderr_is_tty());
  std::int64_t done_before = 0;
  const auto t0 = std::chrono::steady_clock::now();

  std::vector<CellResult> results;
  bool interrupted = false;
  {
    SignalGuard guard;
    for (std::size_t c = 0; c < n_cells && !interrupted; ++c) {
      const MonteCarloJob& cell = job.cells[c];
      const std::filesystem::path cdir = cell_dir(dir, job.plan.cells[c]);
      std::filesystem::create_directories(cdir, ec);
      if (ec) return fail(ExitCode::io_error, "cannot create " + cdir.string() + ": " + ec.message());
      if (!(o.resume && std::filesystem::exists(cdir / kManifestName, ec)))
        if (Status s = write_manifest(cdir, manifest_json(cell, shard, false, 0.0, 0, threads)); !s.ok()) return s;
      RunnerOptions ro;
      ro.settings = cell.settings;
      ro.shard = shard;
      ro.threads = threads;
      ro.lanes = o.lanes;
      ro.records_dir = cdir / kRecordsDir;
      ro.resume = o.resume;
      ro.stop_after_units = budget;
      ro.interrupt = &interrupt_flag();
      ro.progress = [&](const RunProgress& p) {
        RunProgress all = p;
        all.operations_done = done_before + p.operations_done;
        all.operations_total = total;
        all.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        meter.update(all);
      };
      std::vector<StrategyRecords> records;
      const RunnerOutcome outcome = run_montecarlo(cell.config, cell.strategies, ro, &records);
      total -= static_cast<std::int64_t>(outcome.units_resumed) * cell.settings.operations;
      done_before += outcome.operations_run;
      timings[c] = {outcome.units_run, outcome.units_resumed, outcome.operations_run, outcome.seconds};
      if (budget >= 0) budget = std::max<std::int64_t>(0, budget - static_cast<std::int64_t>(outcome.units_run));
      switch (outcome.failure) {
        case RunnerOutcome::Failure::none: break;
        case RunnerOutcome::Failure::records: return fail(ExitCode::bad_input, "cell " + job.plan.cells[c].name + ": " + outcome.error);
        case RunnerOutcome::Failure::io: return fail(ExitCode::io_error, "cell " + job.plan.cells[c].name + ": " + outcome.error);
        case RunnerOutcome::Failure::simulation: return fail(ExitCode::internal, "cell " + job.plan.cells[c].name + ": " + outcome.error);
      }
      if (outcome.units_run > 0) {
        const double rate = outcome.seconds > 0 ? static_cast<double>(outcome.operations_run) / outcome.seconds : 0.0;
        meter.finish();
        std::printf("robustness: cell %zu/%zu %s: %llu units run, %llu resumed, %lld operations in %s s: %s ops/s\n",
                    c + 1, n_cells, job.plan.cells[c].name.c_str(), static_cast<unsigned long long>(outcome.units_run),
                    static_cast<unsigned long long>(outcome.units_resumed), static_cast<long long>(outcome.operations_run),
                    format_short(outcome.seconds).c_str(), format_short(rate).c_str());
        std::fflush(stdout);
      }
      if (!outcome.complete) {
        interrupted = true;
        if (hold) {
          std::fprintf(stderr, "robustness: holding after %lld work units until SIGINT or SIGTERM (test hook)\n",
                       static_cast<long long>(o.hold_after_devices));
          std::fflush(stderr);
          wait_for_interrupt();
        }
        break;
      }
      if (Status s = write_manifest(cdir, manifest_json(cell, shard, true, outcome.seconds, outcome.operations_run, threads));
          !s.ok())
        return s;
      if (shard.count == 1) results.push_back(summarise_cell(job, c, records[0], threads));
    }
  }
  meter.finish();
  double seconds = 0.0;
  std::int64_t operations = 0;
  for (const CellTiming& t : timings) seconds += t.seconds, operations += t.operations;
  std::printf("robustness: %lld operations in %s s: %s ops/s (%d threads)\n", static_cast<long long>(operations),
              format_short(seconds).c_str(), format_short(seconds > 0 ? operations / seconds : 0.0).c_str(), threads);
  std::fflush(stdout);
  if (interrupted) {
    if (Status s = write_manifest(dir, sweep_manifest_json(job, shard, false, timings, threads)); !s.ok()) return s;
    return fail(ExitCode::incomplete, "interrupted: every complete chunk is kept under " + (dir / kCellsDir).string() +
                                          "; run the same command with --resume to continue");
  }
  if (Status s = write_manifest(dir, sweep_manifest_json(job, shard, true, timings, threads)); !s.ok()) return s;
  if (shard.count > 1) {
    std::printf("robustness: shard %s complete; combine the shard directories with: r2r-sim merge --out OUT DIR...\n",
                shard.str().c_str());
    return ok_status();
  }
  std::string headline;
  if (Status s = write_sweep_outputs(job, results, dir, {threads, !o.no_plot}, &headline); !s.ok()) return s;
  std::printf("robustness: %s; wrote %s/report.md\n", headline.c_str(), dir.string().c_str());
  return ok_status();
}

}  // namespace

Registration register_robustness(CLI::App& app) {
  auto o = std::make_shared<RobustnessOptions>();
  CLI::App* cmd = app.add_subcommand("robustness", "The robustness sweep of case study section 11: each effect at "
                                                   "each magnitude x each strategy, as Monte Carlo cells; tables, "
                                                   "figures, report.");
  cmd->add_option("--config", o->config_path, "YAML config file with a 'robustness' section (configs/robustness.yaml).")
      ->required()
      ->type_name("FILE");
  cmd->add_option("--out", o->out_dir, "Output directory (created when missing).")->type_name("DIR");
  o->devices_opt = cmd->add_option("--devices", o->devices, "N per cell, overriding robustness.devices.")->type_name("N");
  o->operations_opt = cmd->add_option("--operations", o->operations,
                                      "K of every strategy, overriding theirs; reads beyond K are dropped, K is read.")
                          ->type_name("K");
  o->threads_opt = cmd->add_option("--threads", o->threads, "Worker threads (0: every core), overriding "
                                                            "robustness.threads. Results do not depend on it.")
                       ->type_name("T");
  o->seed_opt = cmd->add_option("--seed", o->seed, "S, overriding robustness.seed.")->type_name("S");
  o->shard_opt = cmd->add_option("--shard", o->shard, "Run only devices i = k (mod n) of every cell and write their "
                                                      "records (for a cluster; combine with 'r2r-sim merge').")
                     ->type_name("k/n");
  cmd->add_option("--lanes", o->lanes, "Devices of a chunk simulated together on one thread, their plants in "
                                      "lock-step (1: one at a time). Results do not depend on it.")
      ->check(CLI::Range(1, 64))
      ->type_name("L");
  cmd->add_flag("--resume", o->resume, "Continue the sweep in DIR: complete chunk files are loaded (after checking "
                                       "that they belong to this sweep), the rest is run.");
  cmd->add_flag("--progress", o->progress, "Draw the progress bar even when stderr is not a terminal.");
  cmd->add_flag("--no-plot", o->no_plot, "Do not write the figures.");
  cmd->add_flag("--list", o->list, "Print the plan's cells (plant description, K, reads) and exit; runs nothing.");
  cmd->add_option("--stop-after-devices", o->stop_after_devices)->group("");
  cmd->add_option("--hold-after-devices", o->hold_after_devices)->group("");
  cmd->footer(std::string(kFooter) + kExitCodes + common_conventions());
  return {cmd, [o] {
            if (!o->list && o->out_dir.empty()) return fail(ExitCode::bad_input, "--out is required (except with --list)");
            return run_robustness_command(*o);
          }};
}

}  // namespace r2r::sim
