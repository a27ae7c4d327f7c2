#include "r2r/experiment/montecarlo_settings.hpp"

#include <yaml-cpp/yaml.h>

#include <set>
#include <utility>

#include "r2r/config/yaml_reader.hpp"

namespace r2r {

namespace {

// Labels name directories and gnuplot legends: keep them to a portable, quote-free alphabet.
bool valid_label(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-')) return false;
  return true;
}

// Every range problem as (key, message); the key is relative to the section ("labels[1]").
std::vector<std::pair<std::string, std::string>> problems_of(const MonteCarloSettings& s) {
  std::vector<std::pair<std::string, std::string>> p;
  if (s.devices < 1) p.emplace_back("devices", "must be at least 1");
  if (s.operations < 1) p.emplace_back("operations", "must be at least 1");
  if (s.chunk_devices < 1) p.emplace_back("chunk_devices", "must be at least 1");
  if (s.threads < 0) p.emplace_back("threads", "must be 0 (every core) or a positive count");
  for (std::size_t i = 0; i < s.labels.size(); ++i)
    if (!valid_label(s.labels[i]))
      p.emplace_back("labels[" + std::to_string(i) + "]",
                     "'" + s.labels[i] + "' must be 1 to 64 of the characters a-z, 0-9, '_', '-' (it names a directory)");
  return p;
}

}  // namespace

std::string MonteCarloSettings::validate() const {
  std::string e;
  for (const auto& [key, message] : problems_of(*this)) e += key + ": " + message + "\n";
  return e;
}

const std::vector<std::string>& montecarlo_keys() {
  static const std::vector<std::string> keys{"devices", "operations", "seed", "chunk_devices", "threads", "labels"};
  return keys;
}

std::vector<ConfigError> read_montecarlo_settings(const Config& config, MonteCarloSettings* out) {
  MonteCarloSettings s;
  const auto it = config.sections.find("montecarlo");
  YamlContext ctx(section_source(config, "montecarlo"));
  if (it != config.sections.end()) {
    YAML::Node root;
    if (parse_yaml(it->second, ctx, &root)) {
      const MapReader mc(root, "montecarlo", montecarlo_keys(), ctx);
      mc.read("devices", &s.devices);
      mc.read("operations", &s.operations);
      mc.read("seed", &s.seed);
      mc.read("chunk_devices", &s.chunk_devices);
      mc.read("threads", &s.threads);
      const std::vector<YAML::Node> labels = mc.sequence("labels");
      for (std::size_t i = 0; i < labels.size(); ++i) {
        std::string label;
        if (read_value(labels[i], "montecarlo.labels[" + std::to_string(i) + "]", ctx, &label))
          s.labels.push_back(label);
      }
      for (const auto& [key, message] : problems_of(s))  // at the key's line
        ctx.error(mc.mark(key.substr(0, key.find('['))), "montecarlo." + key, message);
    }
  }
  if (ctx.ok()) *out = s;
  return ctx.errors();
}

std::string default_strategy_label(const StrategySpec& spec) {
  if (spec.id == "nelder_mead") return "r2r_im";
  if (spec.id == "r2r_dm") {
    // The option text is the plugin's; read only the one key that names the other reading of R2R-DM (§6).
    try {
      const YAML::Node options = YAML::Load(spec.options_yaml);
      if (options.IsMap() && options["impact"] && options["impact"].IsScalar() &&
          options["impact"].Scalar() == "first")
        return "r2r_dm_first";
    } catch (const YAML::Exception&) {
      // Malformed options are the plugin's to reject, with its own message.
    }
    return "r2r_dm";
  }
  std::string label;
  for (char c : spec.id) label += (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
  return label;
}

std::vector<ExperimentStrategy> experiment_strategies(const Config& config, const MonteCarloSettings& settings,
                                                      std::string* error) {
  std::vector<StrategySpec> specs = config.strategies;
  if (specs.empty()) {
    StrategySpec im, dm;
    im.id = "nelder_mead";
    dm.id = "r2r_dm";
    specs = {im, dm};
  }
  if (!settings.labels.empty() && settings.labels.size() != specs.size()) {
    *error = "montecarlo.labels: " + std::to_string(settings.labels.size()) + " labels for " +
             std::to_string(specs.size()) + " strategies (give one per entry of 'strategies', in order)";
    return {};
  }
  std::vector<ExperimentStrategy> out;
  std::set<std::string> used;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    std::string label = settings.labels.empty() ? default_strategy_label(specs[i]) : settings.labels[i];
    if (used.count(label) != 0) {
      if (!settings.labels.empty()) {
        *error = "montecarlo.labels: '" + label + "' is given twice";
        return {};
      }
      std::string candidate;
      for (int n = 2; used.count(candidate = label + "_" + std::to_string(n)) != 0; ++n) {
      }
      label = candidate;
    }
    if (!valid_label(label)) {
      *error = "strategies[" + std::to_string(i) + "]: the label '" + label +
               "' derived from its id is not a portable directory name; set montecarlo.labels";
      return {};
    }
    used.insert(label);
    out.push_back({label, specs[i]});
  }
  return out;
}

}  // namespace r2r
