#include "robustness_job.hpp"

#include "r2r/experiment/device_simulation.hpp"
#include "r2r/experiment/record_store.hpp"
#include "sim_setup.hpp"

namespace r2r::sim {

namespace {

std::string errors_text(const std::vector<ConfigError>& errors) {
  std::string s;
  for (const ConfigError& e : errors) s += e.str() + "\n";
  return s;
}

// Each cell's Monte Carlo job: its config, settings, the variant's strategy and record layout (no plugin yet).
Status make_cell_jobs(SweepJob* job) {
  job->cells.clear();
  for (const RobustnessCell& cell : job->plan.cells) {
    MonteCarloJob mc;
    mc.config = cell.config;
    mc.config_source = job->config_source + " (cell " + cell.name + ")";
    mc.config_text = cell.config_text;
    mc.settings = cell.settings;
    mc.settings.threads = job->plan.settings.threads;
    std::string error;
    const std::vector<ExperimentStrategy> strategies = experiment_strategies(mc.config, mc.settings, &error);
    if (!error.empty() || strategies.size() != 1)
      return fail(ExitCode::bad_input, job->config_source + ": cell " + cell.name + ": " +
                                           (error.empty() ? "expected one strategy" : error));
    RunnerStrategy r;
    r.strategy = strategies[0];
    r.layout = record_layout(mc.config, r.strategy.spec, mc.settings.operations);
    mc.strategies.push_back(std::move(r));
    job->cells.push_back(std::move(mc));
  }
  return ok_status();
}

nlohmann::json overrides_json(const RobustnessOverrides& o) {
  nlohmann::json j = nlohmann::json::object();
  if (o.devices) j["devices"] = *o.devices;
  if (o.operations) j["operations"] = *o.operations;
  if (o.seed) j["seed"] = *o.seed;
  return j;  // threads: never part of a result
}

}  // namespace

Status load_sweep_text(const std::string& text, const std::string& source, const RobustnessOverrides& overrides,
                       SweepJob* job) {
  ConfigLoad load = load_config_string(text, source);
  if (!load.ok()) return fail(ExitCode::bad_input, "cannot use config '" + source + "':\n" + load.message());
  job->config = std::move(load.config);
  job->config_source = source;
  job->config_text = text;
  job->overrides = overrides;
  const std::vector<ConfigError> errors = read_robustness_plan(job->config, text, overrides, &job->plan);
  if (!errors.empty()) return fail(ExitCode::bad_input, "cannot use config '" + source + "':\n" + errors_text(errors));
  return make_cell_jobs(job);
}

Status load_sweep(const std::string& path, const RobustnessOverrides& overrides, SweepJob* job) {
  std::string text;
  if (std::string e = read_whole_file(path, &text); !e.empty()) return fail(ExitCode::bad_input, e);
  return load_sweep_text(text, path, overrides, job);
}

Status prepare_sweep(SweepJob* job) {
  for (std::size_t c = 0; c < job->cells.size(); ++c)
    if (Status s = prepare_strategies(&job->cells[c]); !s.ok())
      return fail(s.code, job->config_source + ": cell " + job->plan.cells[c].name + ": " + s.message);
  return ok_status();
}

std::uint64_t plan_fingerprint(const SweepJob& job) {
  std::string d = "r2r robustness plan v1\n";
  for (std::size_t c = 0; c < job.cells.size(); ++c)
    d += job.plan.cells[c].name + " " + hex64(job.cells[c].strategies[0].fingerprint) + "\n";
  return fnv1a64(d.data(), d.size());
}

std::filesystem::path cell_dir(const std::filesystem::path& dir, const RobustnessCell& cell) {
  return dir / kCellsDir / cell.name;
}

nlohmann::json sweep_manifest_json(const SweepJob& job, const Shard& shard, bool complete,
                                   const std::vector<CellTiming>& timings, int threads) {
  nlohmann::json cells = nlohmann::json::array();
  for (std::size_t c = 0; c < job.cells.size(); ++c) {
    const RunnerStrategy& r = job.cells[c].strategies[0];
    nlohmann::json cell{{"name", job.plan.cells[c].name},
                        {"strategy", r.strategy.spec.id},
                        {"plugin_version", r.plugin.version},
                        {"fingerprint", hex64(r.fingerprint)}};
    if (c < timings.size())
      cell["last_invocation"] = {{"units_run", timings[c].units_run},
                                 {"units_resumed", timings[c].units_resumed},
                                 {"operations", timings[c].operations},
                                 {"seconds", timings[c].seconds}};
    cells.push_back(std::move(cell));
  }
  return {{"format", kSweepManifestFormat},
          {"config_source", job.config_source},
          {"config_text", job.config_text},
          {"overrides", overrides_json(job.overrides)},
          {"shard", shard.str()},
          {"plan_fingerprint", hex64(plan_fingerprint(job))},
          {"cells", cells},
          {"complete", complete},
          {"threads", threads}};
}

bool is_sweep_dir(const std::filesystem::path& dir) {
  std::string text;
  if (!read_whole_file(dir / kManifestName, &text).empty()) return false;
  try {
    const nlohmann::json m = nlohmann::json::parse(text);
    return m.is_object() && m.value("format", "") == kSweepManifestFormat;
  } catch (const nlohmann::json::exception&) {
    return false;
  }
}

Status read_sweep_manifest(const std::filesystem::path& dir, SweepJob* job, Shard* shard, bool* complete,
                           std::string* fingerprint) {
  const std::filesystem::path file = dir / kManifestName;
  std::string text;
  if (std::string e = read_whole_file(file, &text); !e.empty())
    return fail(ExitCode::bad_input, e + " (not a robustness output directory?)");
  const std::string where = file.string() + ": ";
  try {
    const nlohmann::json m = nlohmann::json::parse(text);
    if (m.at("format") != kSweepManifestFormat)
      return fail(ExitCode::bad_input, where + "format " + m.at("format").dump() + ", expected " + kSweepManifestFormat);
    RobustnessOverrides o;
    const nlohmann::json& oj = m.at("overrides");
    if (oj.contains("devices")) o.devices = oj.at("devices").get<std::uint64_t>();
    if (oj.contains("operations")) o.operations = oj.at("operations").get<int>();
    if (oj.contains("seed")) o.seed = oj.at("seed").get<std::uint64_t>();
    if (Status s = load_sweep_text(m.at("config_text").get<std::string>(), m.at("config_source").get<std::string>(), o,
                                   job);
        !s.ok())
      return fail(s.code, where + "its config no longer loads:\n" + s.message);
    if (std::string e = parse_shard(m.at("shard").get<std::string>(), shard); !e.empty())
      return fail(ExitCode::bad_input, where + e);
    *complete = m.at("complete").get<bool>();
    *fingerprint = m.at("plan_fingerprint").get<std::string>();
    const nlohmann::json& cells = m.at("cells");
    if (cells.size() != job->cells.size())
      return fail(ExitCode::bad_input, where + "lists " + std::to_string(cells.size()) + " cells, its config " +
                                           std::to_string(job->cells.size()));
    for (std::size_t c = 0; c < cells.size(); ++c) {
      if (cells[c].at("name") != job->plan.cells[c].name)
        return fail(ExitCode::bad_input, where + "cell " + std::to_string(c) + " is " + cells[c].at("name").dump() +
                                             ", its config gives '" + job->plan.cells[c].name + "'");
      RunnerStrategy& r = job->cells[c].strategies[0];
      r.plugin.id = r.strategy.spec.id;
      r.plugin.version = cells[c].at("plugin_version").get<std::string>();
      r.fingerprint = run_fingerprint(job->cells[c].config, job->cells[c].settings, r.strategy, r.plugin.version, r.layout);
      if (cells[c].at("fingerprint").get<std::string>() != hex64(r.fingerprint))
        return fail(ExitCode::bad_input, where + "fingerprint of cell " + job->plan.cells[c].name +
                                             " differs from its config's (written by another version of r2r-sim?)");
    }
  } catch (const nlohmann::json::exception& e) {
    return fail(ExitCode::bad_input, where + "not a valid manifest: " + e.what());
  }
  return ok_status();
}

}  // namespace r2r::sim
