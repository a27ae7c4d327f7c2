#include "montecarlo_job.hpp"

#include <charconv>
#include <cstdio>

#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "r2r/experiment/record_store.hpp"
#include "sim_setup.hpp"

namespace r2r::sim {

std::string hex64(std::uint64_t x) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(x));
  return buf;
}

namespace {

std::string errors_text(const std::vector<ConfigError>& errors) {
  std::string s;
  for (const ConfigError& e : errors) s += e.str() + "\n";
  return s;
}

// Labels, specs, layouts of a job whose config and settings are set (no plugins).
Status resolve_strategies(MonteCarloJob* job) {
  std::string error;
  const std::vector<ExperimentStrategy> strategies = experiment_strategies(job->config, job->settings, &error);
  if (!error.empty()) return fail(ExitCode::bad_input, job->config_source + ": " + error);
  job->strategies.clear();
  for (const ExperimentStrategy& s : strategies) {
    RunnerStrategy r;
    r.strategy = s;
    r.layout = record_layout(job->config, s.spec, job->settings.operations);
    job->strategies.push_back(std::move(r));
  }
  return ok_status();
}

}  // namespace

Status check_settings(const MonteCarloSettings& settings, const std::string& origin) {
  const std::string e = settings.validate();
  if (e.empty()) return ok_status();
  return fail(ExitCode::bad_input, origin + ":\n" + e);
}

Status load_job_config(const std::string& path, MonteCarloJob* job) {
  if (Status s = load_config(path, &job->config); !s.ok()) return s;
  job->config_source = path;
  if (std::string e = read_whole_file(path, &job->config_text); !e.empty()) return fail(ExitCode::bad_input, e);
  const std::vector<ConfigError> errors = read_montecarlo_settings(job->config, &job->settings);
  if (!errors.empty()) return fail(ExitCode::bad_input, "cannot use config '" + path + "':\n" + errors_text(errors));
  return resolve_strategies(job);
}

Status prepare_strategies(MonteCarloJob* job) {
  if (Status s = resolve_strategies(job); !s.ok()) return s;
  for (RunnerStrategy& r : job->strategies) {
    PluginLoad found = find_strategy(r.strategy.spec.id);
    if (!found.ok())
      return fail(ExitCode::bad_input, "strategy '" + r.strategy.label + "': " + found.error.message);
    r.plugin = *found.plugin;
    const StrategyProblem problem =
        strategy_problem(job->config, r.strategy.spec, montecarlo_strategy_seed(job->settings.seed, 0));
    if (StrategyCreate made = StrategyInstance::create(r.plugin, problem); !made.ok())
      return fail(ExitCode::bad_input, "strategy '" + r.strategy.label + "': " + made.error.message);
    r.fingerprint = run_fingerprint(job->config, job->settings, r.strategy, r.plugin.version, r.layout);
  }
  return ok_status();
}

nlohmann::json manifest_json(const MonteCarloJob& job, const Shard& shard, bool complete, double seconds,
                             std::int64_t operations, int threads) {
  nlohmann::json strategies = nlohmann::json::array();
  for (const RunnerStrategy& r : job.strategies)
    strategies.push_back({{"label", r.strategy.label},
                          {"id", r.strategy.spec.id},
                          {"options", r.strategy.spec.options_yaml},
                          {"plugin_version", r.plugin.version},
                          {"fingerprint", hex64(r.fingerprint)}});
  return {{"format", kManifestFormat},
          {"config_source", job.config_source},
          {"config_text", job.config_text},
          {"devices", job.settings.devices},
          {"operations", job.settings.operations},
          {"seed", job.settings.seed},
          {"chunk_devices", job.settings.chunk_devices},
          {"labels", job.settings.labels},
          {"shard", shard.str()},
          {"strategies", strategies},
          {"complete", complete},
          {"last_invocation", {{"seconds", seconds}, {"operations", operations}, {"threads", threads}}}};
}

Status write_manifest(const std::filesystem::path& dir, const nlohmann::json& manifest) {
  if (std::string e = write_file_atomically(dir / kManifestName, manifest.dump(2) + "\n"); !e.empty())
    return fail(ExitCode::io_error, e);
  return ok_status();
}

Status read_manifest(const std::filesystem::path& dir, MonteCarloJob* job, Shard* shard, bool* complete) {
  const std::filesystem::path file = dir / kManifestName;
  std::string text;
  if (std::string e = read_whole_file(file, &text); !e.empty())
    return fail(ExitCode::bad_input, e + " (not a montecarlo output directory?)");
  const std::string where = file.string() + ": ";
  try {
    const nlohmann::json m = nlohmann::json::parse(text);
    if (m.at("format") != kManifestFormat)
      return fail(ExitCode::bad_input, where + "format " + m.at("format").dump() + ", expected " + kManifestFormat);
    job->config_source = m.at("config_source").get<std::string>();
    job->config_text = m.at("config_text").get<std::string>();
    ConfigLoad load = load_config_string(job->config_text, job->config_source);
    if (!load.ok()) return fail(ExitCode::bad_input, where + "its config no longer loads:\n" + load.message());
    job->config = std::move(load.config);
    job->settings = MonteCarloSettings{};
    job->settings.devices = m.at("devices").get<std::uint64_t>();
    job->settings.operations = m.at("operations").get<int>();
    job->settings.seed = m.at("seed").get<std::uint64_t>();
    job->settings.chunk_devices = m.at("chunk_devices").get<std::uint64_t>();
    job->settings.labels = m.at("labels").get<std::vector<std::string>>();
    if (Status s = check_settings(job->settings, where + "settings"); !s.ok()) return s;
    if (std::string e = parse_shard(m.at("shard").get<std::string>(), shard); !e.empty())
      return fail(ExitCode::bad_input, where + e);
    *complete = m.at("complete").get<bool>();
    if (Status s = resolve_strategies(job); !s.ok()) return s;
    const nlohmann::json& listed = m.at("strategies");
    if (listed.size() != job->strategies.size())
      return fail(ExitCode::bad_input, where + "lists " + std::to_string(listed.size()) + " strategies, its config " +
                                           std::to_string(job->strategies.size()));
    for (std::size_t k = 0; k < listed.size(); ++k) {
      RunnerStrategy& r = job->strategies[k];
      if (listed[k].at("label") != r.strategy.label)
        return fail(ExitCode::bad_input, where + "strategy " + std::to_string(k) + " is " + listed[k].at("label").dump() +
                                             ", its config gives '" + r.strategy.label + "'");
      r.plugin.id = r.strategy.spec.id;
      r.plugin.version = listed[k].at("plugin_version").get<std::string>();
      const std::string stored = listed[k].at("fingerprint").get<std::string>();
      r.fingerprint = run_fingerprint(job->config, job->settings, r.strategy, r.plugin.version, r.layout);
      if (stored != hex64(r.fingerprint))
        return fail(ExitCode::bad_input, where + "fingerprint of '" + r.strategy.label + "' is " + stored +
                                             " but its config gives " + hex64(r.fingerprint) +
                                             " (written by another version of r2r-sim?)");
    }
  } catch (const nlohmann::json::exception& e) {
    return fail(ExitCode::bad_input, where + "not a valid manifest: " + e.what());
  }
  return ok_status();
}

}  // namespace r2r::sim
