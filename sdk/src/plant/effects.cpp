// Presets and the canonical description of the §11 effects.
#include "r2r/plant/effects.hpp"

#include <charconv>
#include <utility>
#include <vector>

#include "r2r/plant/simulated_relay.hpp"

namespace r2r {

namespace {

// Round-trip text of a double: two descriptions differ when any magnitude differs in any bit.
std::string number(double x) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
  return ec == std::errc() ? std::string(buf, ptr) : std::string("?");
}

using Params = std::vector<std::pair<std::string, std::string>>;  // key, value text (numbers round-trip)
struct Effect {
  std::string name;
  Params params;
};

// The effects in their fixed order (§11 items 1–7 as the chain meets them), each with its non-default values.
std::vector<Effect> effect_list(const SimOptions& o) {
  std::vector<Effect> out;
  const PlantEffects& e = o.effects;
  const DriverOptions& d = e.driver;
  if (d.active()) {
    Params p;
    if (d.gain != 1.0) p.emplace_back("gain", number(d.gain));
    if (d.drop != 0.0) p.emplace_back("drop", number(d.drop));
    if (d.lag != 0.0) p.emplace_back("lag", number(d.lag));
    out.push_back({"driver", p});
  }
  if (e.dynamics.eddy_epsilon != 0.0) out.push_back({"eddy", {{"epsilon", number(e.dynamics.eddy_epsilon)}}});
  if (e.dynamics.gap_kappa != 0.0) out.push_back({"gap", {{"kappa", number(e.dynamics.gap_kappa)}}});
  if (o.contact.restitution != 0.0) out.push_back({"restitution", {{"e", number(o.contact.restitution)}}});
  if (e.drift.active()) {
    Params p;
    if (!e.drift.temperature.empty()) {
      p.emplace_back("alpha_cu", number(e.drift.alpha_cu));
      std::string path;
      for (const TemperaturePoint& t : e.drift.temperature)
        path += (path.empty() ? "" : "/") + std::to_string(t.operation) + ":" + number(t.delta_T);
      p.emplace_back("temperature", path);
    }
    std::string steps;
    for (const ParameterStep& s : e.drift.steps)
      steps += (steps.empty() ? "" : "/") + std::string(Rho::names()[static_cast<std::size_t>(s.component)]) + "@" +
               std::to_string(s.operation) + ":" + number(s.relative);
    if (!steps.empty()) p.emplace_back("steps", steps);
    out.push_back({"drift", p});
  }
  const CurrentSensorOptions& c = e.current_sensor;
  if (c.active()) {
    Params p;
    if (c.gain != 1.0) p.emplace_back("gain", number(c.gain));
    if (c.offset != 0.0) p.emplace_back("offset", number(c.offset));
    if (c.cutoff != 0.0) p.emplace_back("cutoff", number(c.cutoff));
    if (c.delay != 0) p.emplace_back("delay", std::to_string(c.delay));
    out.push_back({"current_sensor", p});
  }
  if (o.sensor.current_sigma > 0.0) out.push_back({"current_noise", {{"sigma", number(o.sensor.current_sigma)}}});
  if (o.sensor.adc)
    out.push_back({"adc", {{"bits", std::to_string(o.sensor.adc_bits)}, {"range", number(o.sensor.adc_range)}}});
  if (o.sensor.resistance_sigma > 0.0)
    out.push_back({"resistance_noise", {{"sigma", number(o.sensor.resistance_sigma)}}});
  if (!o.sensor.impact_sensor) {
    out.push_back({"no_impact_sensor", {}});
  } else if (e.impact_sensor.active()) {
    Params p;
    if (e.impact_sensor.sigma_r != 0.0) p.emplace_back("sigma_r", number(e.impact_sensor.sigma_r));
    if (e.impact_sensor.sigma_f != 0.0) p.emplace_back("sigma_f", number(e.impact_sensor.sigma_f));
    out.push_back({"impact_sensor", p});
  }
  return out;
}

bool is_number(const std::string& s) {
  double x = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
  return ec == std::errc() && ptr == s.data() + s.size();
}

}  // namespace

const char* to_string(EffectsPreset p) { return p == EffectsPreset::realistic ? "realistic" : "none"; }

bool parse_effects_preset(const std::string& s, EffectsPreset* out) {
  if (s == "none") return *out = EffectsPreset::none, true;
  if (s == "realistic") return *out = EffectsPreset::realistic, true;
  return false;
}

void apply_preset(EffectsPreset preset, SimOptions* o) {
  o->effects = PlantEffects{};
  if (preset == EffectsPreset::none) return;
  PlantEffects& e = o->effects;
  e.dynamics.eddy_epsilon = 0.03;
  e.dynamics.gap_kappa = 0.02;
  e.current_sensor.cutoff = 50e3;   // Hz
  e.current_sensor.gain = 1.01;     // the bundle's "gain 1.01": a +1 % sensor gain (a driver gain > 1 is no sag)
  e.driver.drop = 0.3;              // V
  e.impact_sensor.sigma_r = 0.1;
  e.impact_sensor.sigma_f = 0.01;   // m/s
  e.drift.temperature = DriftOptions::standard_temperature_path();
  o->sensor.current_sigma = 1e-3;   // A
  o->sensor.adc = true;
  o->sensor.adc_bits = 12;
  o->sensor.adc_range = 1.0;        // ±A
}

std::string effects_text(const SimOptions& options) {
  const std::vector<Effect> list = effect_list(options);
  if (list.empty()) return "none";
  std::string s;
  for (const Effect& e : list) {
    if (!s.empty()) s += ' ';
    s += e.name;
    if (e.params.empty()) continue;
    s += '(';
    for (std::size_t j = 0; j < e.params.size(); ++j)
      s += (j ? ", " : "") + e.params[j].first + "=" + e.params[j].second;
    s += ')';
  }
  return s;
}

std::string effects_json(const SimOptions& options) {
  const std::vector<Effect> list = effect_list(options);
  if (list.empty()) return "\"none\"";
  // Names and keys are identifiers and the values numbers or paths of digits, '.', ':', '/', '@', '-', 'e' and
  // ρ names: nothing to escape.
  std::string s = "{";
  for (std::size_t k = 0; k < list.size(); ++k) {
    s += (k ? ", \"" : "\"") + list[k].name + "\": {";
    const Params& p = list[k].params;
    for (std::size_t j = 0; j < p.size(); ++j) {
      s += (j ? ", \"" : "\"") + p[j].first + "\": ";
      s += is_number(p[j].second) ? p[j].second : "\"" + p[j].second + "\"";
    }
    s += "}";
  }
  return s + "}";
}

}  // namespace r2r
