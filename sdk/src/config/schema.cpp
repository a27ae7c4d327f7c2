#include "schema.hpp"

#include "r2r/config/config.hpp"
#include "r2r/model/rho.hpp"

namespace r2r {

namespace config_detail {

namespace {

Schema make_schema() {
  Schema s;
  s.top = {"device", "timeline", "mapping", "model", "supply", "pull_in", "actuation", "plant", "strategy", "strategies",
           "adequacy", "reading"};
  for (const auto& e : extension_sections()) s.top.push_back(e);
  s.device = {"nominal", "rho", "seed", "index", "z_min", "z_max"};
  for (const char* n : Rho::names()) s.rho.emplace_back(n);
  s.timeline = {"t_p", "T", "t_f", "f_s", "margin", "margin_ramp"};
  s.supply = {"u_min", "u_max"};
  s.pull_in = {"rated_voltage", "max_duration", "driver_pulse"};
  s.plant = {"integrator", "substeps", "rtol", "contact", "sensor", "noise_seed", "flux_loop", "effects"};
  s.flux_loop = {"kp", "ki"};
  s.contact = {"restitution", "sticking_speed", "resolution", "near_gap"};
  s.sensor = {"current_sigma", "adc", "adc_bits", "adc_range", "resistance_sigma", "impact_sensor"};
  s.effects = {"preset", "eddy", "gap", "drift", "driver", "current_sensor", "impact_sensor"};
  s.eddy = {"epsilon"};
  s.gap = {"kappa"};
  s.drift = {"alpha_cu", "temperature", "steps"};
  s.drift_step = {"operation", "parameter", "relative"};
  s.driver = {"gain", "drop", "lag"};
  s.current_sensor = {"gain", "offset", "cutoff", "delay"};
  s.impact_sensor = {"sigma_r", "sigma_f"};
  s.strategy = {"id", "adapted", "bounds", "initial_step", "options"};
  s.model = {"eddy", "theta10_nominal", "theta10_scale", "theta10_bounds", "theta10_step", "chain"};
  s.chain = {"current_sensor", "driver"};
  s.chain_sensor = {"gain", "offset", "cutoff", "order", "q", "delay"};
  s.chain_driver = {"gain", "drop", "lag"};
  s.adequacy = {"factor", "window", "warmup", "sigma", "numerical_floor", "converging_factor", "sigma_min",
                "sigma_max", "sigma_jump", "consistency", "consistency_tolerance", "consistency_theta10"};
  return s;
}

void add_section(std::vector<std::string>* keys, const std::string& prefix, const std::vector<std::string>& sub) {
  for (const auto& k : sub) keys->push_back(prefix + "." + k);
}

}  // namespace

const Schema& schema() {
  static const Schema s = make_schema();
  return s;
}

}  // namespace config_detail

const std::vector<std::string>& extension_sections() {
  static const std::vector<std::string> s{"daemon", "montecarlo", "run", "experiment", "robustness"};
  return s;
}

const std::vector<std::string>& config_keys() {
  static const std::vector<std::string> keys = [] {
    const auto& s = config_detail::schema();
    std::vector<std::string> k(s.top.begin(), s.top.end());
    config_detail::add_section(&k, "device", s.device);
    config_detail::add_section(&k, "device.rho", s.rho);
    config_detail::add_section(&k, "timeline", s.timeline);
    config_detail::add_section(&k, "model", s.model);
    config_detail::add_section(&k, "model.chain", s.chain);
    config_detail::add_section(&k, "model.chain.current_sensor", s.chain_sensor);
    config_detail::add_section(&k, "model.chain.driver", s.chain_driver);
    config_detail::add_section(&k, "adequacy", s.adequacy);
    config_detail::add_section(&k, "supply", s.supply);
    config_detail::add_section(&k, "pull_in", s.pull_in);
    config_detail::add_section(&k, "plant", s.plant);
    config_detail::add_section(&k, "plant.contact", s.contact);
    config_detail::add_section(&k, "plant.sensor", s.sensor);
    config_detail::add_section(&k, "plant.flux_loop", s.flux_loop);
    config_detail::add_section(&k, "plant.effects", s.effects);
    config_detail::add_section(&k, "plant.effects.eddy", s.eddy);
    config_detail::add_section(&k, "plant.effects.gap", s.gap);
    config_detail::add_section(&k, "plant.effects.drift", s.drift);
    config_detail::add_section(&k, "plant.effects.driver", s.driver);
    config_detail::add_section(&k, "plant.effects.current_sensor", s.current_sensor);
    config_detail::add_section(&k, "plant.effects.impact_sensor", s.impact_sensor);
    config_detail::add_section(&k, "strategy", s.strategy);
    return k;
  }();
  return keys;
}

}  // namespace r2r
