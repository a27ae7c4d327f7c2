// r2r-sim run: one strategy adapting on one simulated device for K operations (case study §7): the run-to-run
// loop of DeviceRun, one row per operation, and a convergence figure. R2R-IM against R2R-DM is a change of
// --strategy (nelder_mead, r2r_dm) on the same device.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <memory>
#include <vector>

#include "cli_values.hpp"
#include "command.hpp"
#include "r2r/adapt/strategy_host.hpp"
#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "r2r/plant/plant_theta.hpp"
#include "run_output.hpp"
#include "run_progress.hpp"
#include "run_timing.hpp"
#include "sim_setup.hpp"
#include "staged_output.hpp"
#include "summary_json.hpp"

namespace r2r::sim {

namespace {

// More operations than this is a typo, not a run: the CSV alone would take gigabytes.
constexpr std::int64_t kMaxOperations = 10'000'000;

struct RunOptions {
  std::string config_path;
  std::string out_dir;
  std::string strategy;
  CLI::Option* strategy_opt = nullptr;
  std::string mapping;
  CLI::Option* mapping_opt = nullptr;
  std::string options_yaml;
  CLI::Option* options_opt = nullptr;
  std::string operations;
  DeviceFlags device;
  IntegratorFlag integrator;
  bool no_plot = false;
  bool quiet = false;
};

const char* kFooter =
    "Reads:\n"
    "  the config FILE (device, timeline, mapping, supply, pull_in, actuation, plant, strategy). --strategy replaces\n"
    "  strategy.id, --options replaces strategy.options (a YAML mapping, e.g. '{impact: first}' or\n"
    "  '{algorithm: LN_SBPLX}'), --mapping replaces mapping, --rho or --seed/--device-index replace device.\n"
    "  The strategy plugin r2r_strategy_<ID>.so is searched in $R2R_PLUGIN_PATH (colon-separated), then (by an\n"
    "  installed r2r-sim) in the administrator's directory (/usr/local/lib/r2r/plugins unless built with another\n"
    "  R2R_LOCAL_PLUGIN_DIR), then in the installed plugin directory, then next to the executable\n"
    "  (../lib/r2r/plugins, a build tree); the first directory holding the id wins.\n"
    "Does:\n"
    "  creates the strategy for the config's problem (theta_nom of the nominal device with the config's stops,\n"
    "  adapted components, bounds, initial step; strategy seed: the Monte Carlo's for device I of seed S), measures\n"
    "  R-hat at power-up, then K times: ask theta-hat, check it (bounds, feasibility; a failed ask runs the best\n"
    "  feasible theta-hat and is told +inf, 'fallback'), compute the profile, operate the simulated device (pull-in\n"
    "  guarantee included), compute the metrics, tell the strategy. Operation k uses the R-hat of operation k-1.\n"
    "  A progress line (k/K, rate, J, NRMSE_z) goes to stderr unless --quiet.\n"
    "  With --strategy a,b,...: each strategy runs on the same device with the same noise; DIR/<id>/ gets what\n"
    "  DIR gets for one strategy (without the figure), DIR/convergence.png draws them all on the same axes\n"
    "  (one theta panel each), DIR/summary.json lists them with their last operation.\n"
    "Writes into DIR (created when missing), only once all K operations are done:\n"
    "  operations.csv   one row per operation; header k,J,v_c,v_c_first,t_c_error,t_near_error,nrmse_z,\n"
    "                   closed_in_window,failure,fallback,R_hat, then theta_over_nom_<j> for every adapted j, then\n"
    "                   theta_over_true_<j> for every adapted j (theta-hat as used over theta_nom and over the\n"
    "                   device's true theta). Units: k 1-based, J [A^2*s], v_c, v_c_first [m/s] (largest and first\n"
    "                   impact speed), t_c_error, t_near_error [s], nrmse_z [1], R_hat [Ohm] (measured after the\n"
    "                   hold), flags 0/1. Metrics are those of the operation actually performed. An empty field is\n"
    "                   a value that does not apply (no impact, not closed). Shortest round-trip numbers.\n"
    "  summary.json     strategy (id, version, file, options), mapping, effects (the plant's effects beyond the\n"
    "                   model, case study 11: \"none\" or an object), device and theta_true, adapted, operations,\n"
    "                   the metrics of the last operation ('final'), the verdicts after it ('adequacy':\n"
    "                   model_inadequate, ratio J/J_noise, converging; theta_inconsistent, null unless\n"
    "                   adequacy.consistency is on and the strategy's theta-hat models the current), and the wall\n"
    "                   time spent inside the strategy per operation (ask + tell + best: 'strategy_seconds' mean,\n"
    "                   median, p90, max, first, total)\n"
    "                   and of the whole loop ('loop_seconds'). Timings are the only non-reproducible numbers.\n"
    "  strategy_state   the strategy's saved state after operation K, its own bytes (what r2rd keeps in its\n"
    "                   state file; e.g. nelder_mead's text lists its simplex and, with recovery options, its\n"
    "                   'restarts' count).\n"
    "  convergence.png  J (log), NRMSE_z (log), v_c and theta-hat_j/theta_j,true against the operation (gnuplot,\n"
    "                   script convergence.gp). Skipped with a warning, exit 0, when gnuplot is not on PATH\n"
    "                   (Debian package gnuplot-nox) or with --no-plot.\n"
    "  An unknown strategy id (the ids found are listed) or options the plugin refuses are bad input (exit 2).\n"
    "  An infeasible or out-of-bounds ask is a fallback recorded in the CSV, never exit 3. Exit 1 also when the\n"
    "  strategy fails a call during the run (its message is printed); nothing is written.\n\n";

double percentile_of_sorted(const std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  const double h = q * static_cast<double>(v.size() - 1);  // Hyndman–Fan type 7
  const auto lo = static_cast<std::size_t>(h);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

nlohmann::json timing_json(const std::vector<double>& per_operation) {
  std::vector<double> s = per_operation;
  std::sort(s.begin(), s.end());
  double total = 0.0;
  for (double x : per_operation) total += x;
  return {{"first", per_operation.empty() ? 0.0 : per_operation.front()},
          {"mean", per_operation.empty() ? 0.0 : total / static_cast<double>(per_operation.size())},
          {"median", percentile_of_sorted(s, 0.5)},
          {"p90", percentile_of_sorted(s, 0.9)},
          {"max", s.empty() ? 0.0 : s.back()},
          {"total", total}};
}

// --strategy a,b,...: the ids, in order, without repeats. Empty: the config's strategy.id.
Status parse_strategy_list(const RunOptions& o, std::vector<std::string>* ids) {
  ids->clear();
  if (o.strategy_opt->count() == 0) return ok_status();
  std::size_t start = 0;
  while (start <= o.strategy.size()) {
    const std::size_t comma = std::min(o.strategy.find(',', start), o.strategy.size());
    const std::string id = o.strategy.substr(start, comma - start);
    if (id.empty()) return fail(ExitCode::bad_input, "--strategy: '" + o.strategy + "' has an empty id (ID[,ID...])");
    if (std::find(ids->begin(), ids->end(), id) != ids->end())
      return fail(ExitCode::bad_input, "--strategy: '" + id + "' is given twice");
    ids->push_back(id);
    start = comma + 1;
  }
  if (ids->size() > 1 && o.options_opt->count() > 0)
    return fail(ExitCode::bad_input, "--options is for one strategy; with several (--strategy " + o.strategy +
                                         ") each runs with the config's strategy.options only if it has none");
  return ok_status();
}

// The flags that change the config: mapping, strategy id and options.
Status apply_run_flags(const RunOptions& o, const std::string& id, Config* cfg) {
  if (o.mapping_opt->count() > 0 && !parse_mapping(o.mapping, &cfg->mapping))
    return fail(ExitCode::bad_input, "--mapping: '" + o.mapping + "' is not paper or stops");
  if (!id.empty()) cfg->strategy.id = id;
  if (o.options_opt->count() > 0) cfg->strategy.options_yaml = o.options_yaml;
  if (const std::string e = cfg->strategy.validate(cfg->mapping, cfg->model); !e.empty()) {
    std::string lines;
    std::size_t start = 0;
    while (start < e.size()) {
      const std::size_t end = std::min(e.find('\n', start), e.size());
      lines += "\n  strategy." + e.substr(start, end - start);
      start = end + 1;
    }
    return fail(ExitCode::bad_input, "the strategy (config " + o.config_path + " with --strategy/--options/--mapping) "
                                     "is not usable under mapping '" + to_string(cfg->mapping) + "':" + lines);
  }
  return ok_status();
}

// One strategy's K operations on the device: its rows, its summary.json, its last operation.
struct StrategyRun {
  std::string id;
  std::vector<int> adapted;
  std::unique_ptr<OperationsCsv> csv;
  nlohmann::json summary;
  std::string state;  // the strategy's saved state after operation K (its own bytes, as r2rd stores them)
  OperationRecord last;
};

Status run_strategy(const RunOptions& o, const Config& cfg, std::uint64_t K, const std::string& progress_label,
                    StrategyRun* out) {
  const Rho rho = cfg.device.resolve();
  const PluginLoad found = find_strategy(cfg.strategy.id);
  if (!found.ok()) return fail(ExitCode::bad_input, found.error.message);
  const StrategyPlugin plugin = timed(*found.plugin);
  const std::uint64_t strategy_seed = montecarlo_strategy_seed(cfg.plant.noise_seed, cfg.plant.device_index);
  const StrategyProblem problem = strategy_problem(cfg, cfg.strategy, strategy_seed);
  StrategyCreate made = StrategyInstance::create(plugin, problem);
  if (!made.ok()) return fail(ExitCode::bad_input, made.error.message);
  out->id = plugin.id;
  out->adapted = problem.adapted_or_default();

  DeviceRun run(cfg, rho, cfg.plant.noise_seed, cfg.plant.device_index, std::move(*made.instance));
  out->csv = std::make_unique<OperationsCsv>(out->adapted, problem.theta_nominal, plant_theta(rho, cfg.plant.effects));
  std::vector<double> strategy_seconds;
  strategy_seconds.reserve(K);
  RunProgress progress(static_cast<std::int64_t>(K), !o.quiet, progress_label);
  OperationRecord& record = out->last;
  take_strategy_seconds();  // creation is not an operation
  const auto loop_start = std::chrono::steady_clock::now();
  for (std::uint64_t k = 1; k <= K; ++k) {
    const StrategyStatus st = run.step(&record);
    strategy_seconds.push_back(take_strategy_seconds());
    if (!st.ok()) {
      progress.finish();
      return fail(ExitCode::internal, plugin.id + ", operation " + std::to_string(k) + ": " + st.message +
                                          "; nothing written to " + o.out_dir);
    }
    out->csv->add(record);
    progress.update(static_cast<std::int64_t>(k), record.metrics.J, record.metrics.nrmse_z);
  }
  const double loop_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - loop_start).count();
  progress.finish();
  if (const StrategyStatus st = run.strategy().save_state(&out->state); !st.ok())
    return fail(ExitCode::internal, plugin.id + ": save_state after operation " + std::to_string(K) + ": " +
                                        st.message + "; nothing written to " + o.out_dir);

  nlohmann::json& summary = out->summary;
  summary["command"] = "run";
  summary["config"] = o.config_path;
  summary["strategy"] = {{"id", plugin.id},
                         {"version", plugin.version},
                         {"file", plugin.file.string()},
                         {"options", cfg.strategy.options_yaml},
                         {"seed", strategy_seed}};
  summary["mapping"] = to_string(cfg.mapping);
  summary["integrator"] = to_string(cfg.plant.integrator);
  summary["effects"] = nlohmann::json::parse(effects_json(cfg.plant));  // §11: "none" or the effects
  summary["chain"] = cfg.chain.text();  // the measurement chain in the model: "none" or its stages
  summary["actuation"] = to_string(cfg.actuation);
  summary["device"] = rho_json(rho);
  summary["device_spec"] = device_spec_json(cfg.device);
  summary["theta_true"] = theta_json(plant_theta(rho, cfg.plant.effects));
  summary["theta_nominal"] = theta_json(problem.theta_nominal);
  summary["adapted"] = out->adapted;
  summary["operations"] = K;
  summary["final"] = metrics_json(record.metrics);
  summary["final"]["fallback"] = record.fallback;
  // The verdicts after operation K (docs/strategies.md "Model adequacy"): each its own, as r2rd's status has them.
  const AdequacyState& a = run.pipeline().adequacy().state();
  const auto finite = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  summary["adequacy"] = {{"model_inadequate", a.inadequate},
                         {"ratio", finite(a.ratio)},
                         {"converging", a.converging},
                         {"theta_inconsistent", nullptr}};
  if (run.pipeline().consistency_enabled()) {
    const ConsistencyState& c = run.pipeline().consistency().state();
    const auto four = [&](const std::array<double, 4>& v) {
      return nlohmann::json{{"5", finite(v[0])}, {"6", finite(v[1])}, {"8", finite(v[2])}, {"10", finite(v[3])}};
    };
    summary["adequacy"]["theta_inconsistent"] = {{"active", c.inconsistent},
                                                 {"since", c.inconsistent ? nlohmann::json(c.since) : nullptr},
                                                 {"converged", c.converged},
                                                 {"worst", c.worst != 0 ? nlohmann::json(c.worst) : nullptr},
                                                 {"excess", finite(c.excess)},
                                                 {"deviation", four(c.deviation)},
                                                 {"allowed", four(c.allowed)}};
  }
  summary["strategy_seconds"] = timing_json(strategy_seconds);
  summary["loop_seconds"] = loop_seconds;
  summary["units"] = {{"J", "A^2*s"},           {"v_c", "m/s"},          {"t_c_error", "s"},
                      {"t_near_error", "s"},     {"nrmse_z", "1"},        {"R_hat", "Ohm"},
                      {"strategy_seconds", "s"}, {"loop_seconds", "s"}};
  return ok_status();
}

std::string final_text(const OperationRecord& r) {
  return "last J = " + format_short(r.metrics.J) + " A^2*s, NRMSE_z = " + format_short(r.metrics.nrmse_z) +
         ", v_c = " + format_short(r.metrics.v_c) + " m/s";
}

Status run_run(const RunOptions& o) {
  Config base;
  if (Status s = load_config(o.config_path, &base); !s.ok()) return s;
  if (Status s = apply_device_flags(o.device, &base); !s.ok()) return s;
  if (Status s = apply_integrator_flag(o.integrator, &base); !s.ok()) return s;
  std::vector<std::string> ids;
  if (Status s = parse_strategy_list(o, &ids); !s.ok()) return s;
  if (ids.empty()) ids.push_back("");  // the config's
  std::vector<Config> configs(ids.size(), base);
  for (std::size_t i = 0; i < ids.size(); ++i)
    if (Status s = apply_run_flags(o, ids[i], &configs[i]); !s.ok()) return s;
  std::uint64_t K = 0;
  if (!parse_uint64(o.operations, &K) || K < 1 || K > static_cast<std::uint64_t>(kMaxOperations))
    return fail(ExitCode::bad_input, "--operations: '" + o.operations + "' is not an integer in 1.." +
                                         std::to_string(kMaxOperations));

  // Every plugin is found before any runs (an unknown id in the list costs no work).
  for (const Config& c : configs)
    if (const PluginLoad found = find_strategy(c.strategy.id); !found.ok())
      return fail(ExitCode::bad_input, found.error.message);
  // Every strategy on the same device, with the same noise streams: a paired comparison.
  std::vector<StrategyRun> runs(ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i)
    if (Status s = run_strategy(o, configs[i], K, ids.size() > 1 ? "run " + configs[i].strategy.id : "run", &runs[i]);
        !s.ok())
      return s;
  const Config& cfg = configs.front();

  if (runs.size() == 1) {
    const StrategyRun& r = runs.front();
    StagedOutput out(o.out_dir);
    if (Status s = out.open(); !s.ok()) return s;
    if (Status s = out.write("operations.csv", r.csv->text()); !s.ok()) return s;
    if (Status s = out.write("strategy_state", r.state); !s.ok()) return s;
    bool plotted = false;
    if (!o.no_plot) {
      const std::string title = "r2r-sim run: strategy " + r.id + ", mapping " + to_string(cfg.mapping) + ", " +
                                std::to_string(K) + " operations, " + final_text(r.last);
      if (Status s = stage_convergence_plot(out, {{r.id, out.temp_path("operations.csv")}}, r.adapted, title, &plotted);
          !s.ok())
        return s;
    }
    if (Status s = out.write("summary.json", dump(r.summary)); !s.ok()) return s;
    if (Status s = out.commit(); !s.ok()) return s;
    std::printf("run: %s, %llu operations, %s; strategy %.3g ms/operation; wrote %s/{operations.csv,strategy_state,%ssummary.json}\n",
                r.id.c_str(), static_cast<unsigned long long>(K), final_text(r.last).c_str(),
                1e3 * r.summary["strategy_seconds"]["mean"].get<double>(), o.out_dir.c_str(),
                plotted ? "convergence.png," : "");
    return ok_status();
  }

  // Several: DIR/<id>/ as a single run would write it (without a figure), then DIR/convergence.png with every
  // strategy on the same axes and DIR/summary.json listing them.
  const std::filesystem::path dir(o.out_dir);
  std::vector<std::unique_ptr<StagedOutput>> parts;
  nlohmann::json listed = nlohmann::json::array();
  for (const StrategyRun& r : runs) {
    parts.push_back(std::make_unique<StagedOutput>(dir / r.id));
    if (Status s = parts.back()->open(); !s.ok()) return s;
    if (Status s = parts.back()->write("operations.csv", r.csv->text()); !s.ok()) return s;
    if (Status s = parts.back()->write("strategy_state", r.state); !s.ok()) return s;
    if (Status s = parts.back()->write("summary.json", dump(r.summary)); !s.ok()) return s;
    listed.push_back({{"id", r.id}, {"dir", r.id}, {"final", r.summary["final"]}});
  }
  StagedOutput out(dir);
  if (Status s = out.open(); !s.ok()) return s;
  bool plotted = false;
  if (!o.no_plot) {
    std::vector<ConvergenceSeries> series;
    std::string names;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      series.push_back({runs[i].id, parts[i]->temp_path("operations.csv")});
      names += (names.empty() ? "" : " vs ") + runs[i].id;
    }
    const std::string title = "r2r-sim run: " + names + " on one device, mapping " + to_string(cfg.mapping) + ", " +
                              std::to_string(K) + " operations";
    if (Status s = stage_convergence_plot(out, series, runs.front().adapted, title, &plotted); !s.ok()) return s;
  }
  nlohmann::json summary = {{"command", "run"},
                            {"config", o.config_path},
                            {"mapping", to_string(cfg.mapping)},
                            {"device", rho_json(cfg.device.resolve())},
                            {"device_spec", device_spec_json(cfg.device)},
                            {"operations", K},
                            {"strategies", listed}};
  if (Status s = out.write("summary.json", dump(summary)); !s.ok()) return s;
  for (auto& p : parts)
    if (Status s = p->commit(); !s.ok()) return s;
  if (Status s = out.commit(); !s.ok()) return s;
  for (const StrategyRun& r : runs)
    std::printf("run: %s, %llu operations, %s; wrote %s/%s/\n", r.id.c_str(), static_cast<unsigned long long>(K),
                final_text(r.last).c_str(), o.out_dir.c_str(), r.id.c_str());
  std::printf("run: wrote %s/{%ssummary.json}\n", o.out_dir.c_str(), plotted ? "convergence.png," : "");
  return ok_status();
}

}  // namespace

Registration register_run(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand("run", "A strategy adapting theta-hat on one simulated device for K operations; "
                                            "writes operations.csv, summary.json, convergence.png.");
  cmd->add_option("--config", o->config_path, "YAML config file (see docs/ for the keys).")
      ->required()
      ->type_name("FILE");
  o->strategy_opt = cmd->add_option("--strategy", o->strategy,
                                    "Strategy plugin id, replacing strategy.id of the config: nelder_mead (R2R-IM), "
                                    "r2r_dm (R2R-DM), ceres, subspace, nlopt, or any plugin found. Several, "
                                    "comma-separated, run one after the other on the same device, drawn on the "
                                    "same axes.");
  o->strategy_opt->type_name("ID[,ID...]");
  o->options_opt = cmd->add_option("--options", o->options_yaml,
                                   "The strategy's options as a YAML mapping, replacing strategy.options of the "
                                   "config, e.g. '{loss: huber, loss_scale: 1e-3}'.");
  o->options_opt->type_name("YAML");
  o->mapping_opt = cmd->add_option("--mapping", o->mapping, "Stroke mapping, replacing mapping of the config: paper "
                                                            "(theta8, theta9 fixed) or stops (adapted).")
                       ->check(CLI::IsMember({"paper", "stops"}));
  o->mapping_opt->type_name("paper|stops");
  add_device_flags(cmd, &o->device);
  add_integrator_flag(cmd, &o->integrator);
  cmd->add_option("--operations", o->operations, "Number of operations K (1..10000000).")
      ->required()
      ->type_name("K");
  cmd->add_option("--out", o->out_dir, "Output directory (created when missing).")->required()->type_name("DIR");
  cmd->add_flag("--no-plot", o->no_plot, "Do not write convergence.png.");
  cmd->add_flag("--quiet", o->quiet, "No progress line on stderr.");
  cmd->footer(std::string(kFooter) + common_footer());
  return {cmd, [o] { return run_run(*o); }};
}

}  // namespace r2r::sim
