// Config as a value: error text, positions, device resolution and the cross-field validation shared by the
// loader and by code that builds a Config directly.
#include "r2r/config/config.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "problems.hpp"
#include "r2r/adapt/strategy_id.hpp"
#include "r2r/config/yaml_reader.hpp"
#include "r2r/model/device.hpp"

namespace r2r {

namespace {

using config_detail::format_number;
using config_detail::Problems;

// "key: message" lines (the validate() format) split into key and message.
std::vector<std::pair<std::string, std::string>> split_problems(const std::string& text) {
  std::vector<std::pair<std::string, std::string>> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    const auto colon = line.find(": ");
    if (colon == std::string::npos)
      out.emplace_back("", line);
    else
      out.emplace_back(line.substr(0, colon), line.substr(colon + 2));
  }
  return out;
}

// "strategies[1].bounds" -> "strategies[1]" -> "strategies" -> "".
std::string parent_key(const std::string& key) {
  const auto cut = key.find_last_of(".[");
  return cut == std::string::npos ? std::string() : key.substr(0, cut);
}

void validate_adapted(const std::vector<int>& adapted, Mapping mapping, bool eddy, Problems* p) {
  std::set<int> seen;
  for (std::size_t i = 0; i < adapted.size(); ++i) {
    const int j = adapted[i];
    const std::string key = "adapted[" + std::to_string(i) + "]";
    if (j < 1 || j > Theta::kSize)
      p->add(key, "must be a component of theta in 1..10, got " + std::to_string(j));
    else if (j == Theta::kEddy && !eddy)
      p->add(key, "theta10 (the eddy loop, 1/R_e) is adapted only with the extended model: set model.eddy: true");
    else if (j == 7)
      p->add(key, "theta7 = R is measured (R_hat), never adapted");
    else if (!seen.insert(j).second)
      p->add(key, "theta" + std::to_string(j) + " is listed twice");
    else if (mapping == Mapping::paper && j >= 8)
      p->add(key, "theta" + std::to_string(j) + " (a stop coordinate) is adapted only under mapping: stops");
  }
}

}  // namespace

std::string ConfigError::str() const {
  std::string s = file;
  if (line > 0) s += ":" + std::to_string(line) + ":" + std::to_string(column);
  if (!s.empty()) s += ": ";
  if (!key.empty()) s += key + ": ";
  return s + message;
}

std::string ConfigLoad::message() const {
  std::string s;
  for (const auto& e : errors) s += e.str() + "\n";
  return s;
}

Rho DeviceSpec::resolve() const {
  switch (kind) {
    case Kind::rho:
      return rho;
    case Kind::seeded: {
      Rho nominal = Rho::nominal();
      nominal.z_min = rho.z_min;
      nominal.z_max = rho.z_max;
      return device_rho(seed, index, nominal);
    }
    case Kind::nominal:
      break;
  }
  Rho nominal = Rho::nominal();
  nominal.z_min = rho.z_min;
  nominal.z_max = rho.z_max;
  return nominal;
}

std::string DeviceSpec::validate() const {
  Problems p;
  // The stops are device keys; ρ's components live under device.rho.
  for (const auto& [key, message] : split_problems(resolve().validate()))
    p.add(key == "z_min" || key == "z_max" ? key : "rho." + key, message);
  return p.str();
}

std::string StrategySpec::validate(Mapping mapping, const ModelOptions& model) const {
  Problems p;
  if (!is_valid_strategy_id(id))
    p.add("id", std::string("must be a plugin id (") + kStrategyIdRule + "), got '" + id + "'");
  validate_adapted(adapted, mapping, model.eddy, &p);
  bool bounds_ok = p.finite("bounds", bound_lower) && p.finite("bounds", bound_upper);
  // x = θ̂/θ_nom starts at 1 (operation 1 uses θ_nom), so the box must contain 1 strictly and stay positive.
  if (bounds_ok && !(0 < bound_lower && bound_lower < 1 && 1 < bound_upper)) {
    p.add("bounds", "need 0 < lower < 1 < upper, got [" + format_number(bound_lower) + ", " +
                        format_number(bound_upper) + "]");
    bounds_ok = false;
  }
  if (p.positive("initial_step", initial_step, "") && bounds_ok && 1 + initial_step > bound_upper)
    p.add("initial_step", "the first simplex vertices 1 + " + format_number(initial_step) +
                              " must lie within the upper bound " + format_number(bound_upper));
  if (!options_yaml.empty()) {
    YamlContext ctx;
    YAML::Node node;
    if (!parse_yaml(options_yaml, ctx, &node))
      p.add("options", "not valid YAML: " + ctx.errors().front().message);
    else if (!node.IsMap() && !node.IsNull())
      p.add("options", "must be a YAML mapping, got " + describe(node));
  }
  return p.str();
}

AdequacyOptions Config::adequacy_for_simulator() const {
  AdequacyOptions a = adequacy;
  if (std::isnan(a.sigma)) {
    a.sigma = plant.sensor.current_sigma;
    a.adc_step = plant.sensor.adc ? 2.0 * plant.sensor.adc_range / std::ldexp(1.0, plant.sensor.adc_bits) : 0.0;
  }
  return a;
}

int Config::section_line(const std::string& name) const {
  const auto it = section_lines.find(name);
  return it == section_lines.end() ? 0 : it->second;
}

namespace {

// A problem found by a cross-field check is filed under one key, but the user may have written only another
// of the keys involved (only T, not t_f): point at the first of these that was written.
const std::map<std::string, std::vector<std::string>>& related_keys() {
  static const std::map<std::string, std::vector<std::string>> m{
      {"device.rho.z_s", {"device.z_max"}},
      {"device.z_max", {"device.z_min"}},
      {"timeline.t_f", {"timeline.T", "timeline.t_p", "timeline.f_s"}},
      {"timeline.margin_ramp", {"timeline.t_f", "timeline.T", "timeline.t_p"}},
      {"supply.u_max", {"supply.u_min"}},
      {"pull_in.rated_voltage", {"supply.u_max"}},
      {"strategy.initial_step", {"strategy.bounds"}},
      {"model.theta10_bounds", {"model.theta10_nominal", "model.theta10_scale"}},
      {"adequacy.sigma_max", {"adequacy.sigma_min"}},
  };
  return m;
}

}  // namespace

ConfigPosition Config::position(const std::string& dotted_key) const {
  if (const auto it = positions.find(dotted_key); it != positions.end()) return it->second;
  if (const auto rel = related_keys().find(dotted_key); rel != related_keys().end())
    for (const auto& k : rel->second)
      if (const auto it = positions.find(k); it != positions.end()) return it->second;
  for (std::string k = dotted_key; !k.empty(); k = parent_key(k)) {
    const auto it = positions.find(k);
    if (it != positions.end()) return it->second;
  }
  return {};
}

std::vector<ConfigError> Config::validate() const {
  std::vector<ConfigError> out;
  // Each struct names its own keys; prefixing them gives the dotted key whose line the loader recorded.
  const auto add = [&](const std::string& prefix, const std::string& problems) {
    for (const auto& [key, message] : split_problems(problems)) {
      const std::string dotted = key.empty() ? prefix : prefix + "." + key;
      const ConfigPosition at = position(dotted);
      out.push_back(ConfigError{source, at.line, at.column, dotted, message});
    }
  };
  add("device", device.validate());
  add("timeline", timeline.validate());
  add("supply", supply.validate());
  add("pull_in", pull_in.validate());
  add("plant", plant.validate());
  add("model", model.validate());
  add("model.chain", chain.validate());
  add("adequacy", adequacy.validate());
  add("strategy", strategy.validate(mapping, model));
  for (std::size_t i = 0; i < strategies.size(); ++i)
    add("strategies[" + std::to_string(i) + "]", strategies[i].validate(mapping, model));

  // The flux loop runs at the timeline's sample rate.
  if (timeline.validate().empty()) add("plant.flux_loop", plant.flux_loop.validate(timeline.dt()));

  // The plant's effects against the rest of the config.
  const PlantEffects& fx = plant.effects;
  if (timeline.validate().empty() && fx.current_sensor.delay >= timeline.samples())
    add("plant.effects.current_sensor", "delay: " + std::to_string(fx.current_sensor.delay) +
                                            " samples must be shorter than the window of " +
                                            std::to_string(timeline.samples()) + " samples");
  // The model's delay, too, is shorter than the window; its pre-compensated drop leaves the supply some room.
  if (timeline.validate().empty() && chain.current_sensor.validate().empty() &&
      chain.current_sensor.delay >= timeline.samples())
    add("model.chain.current_sensor", "delay: " + format_number(chain.current_sensor.delay) +
                                          " samples must be shorter than the window of " +
                                          std::to_string(timeline.samples()) + " samples");
  if (supply.validate().empty() && chain.driver.validate().empty() && chain.driver.drop >= supply.u_max)
    add("model.chain.driver", "drop: " + format_number(chain.driver.drop) + " V must be below supply.u_max = " +
                                  format_number(supply.u_max) + " V");
  if (device.validate().empty() && fx.drift.validate().empty()) {
    // Every device the drift schedule makes must be physical: check it where each change starts.
    const Rho base = device.resolve();
    for (std::size_t j = 0; j < fx.drift.steps.size(); ++j) {
      const std::string bad = fx.drift.at(base, fx.drift.steps[j].operation).validate();
      if (!bad.empty())
        add("plant.effects.drift", "steps[" + std::to_string(j) + "]: the device after this step is not physical: " +
                                       bad.substr(0, bad.find('\n')));
    }
  }

  // The pull-in guarantee applies the rated voltage through the same driver as the profile.
  if (supply.validate().empty() && pull_in.validate().empty() && pull_in.rated_voltage > supply.u_max)
    add("pull_in", "rated_voltage: " + format_number(pull_in.rated_voltage) + " V exceeds supply.u_max = " +
                       format_number(supply.u_max) + " V");
  return out;
}

}  // namespace r2r
