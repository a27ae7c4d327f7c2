// The YAML configuration of a simulated relay and its controller (case study §2–§5), validated as a whole.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "r2r/adapt/adequacy.hpp"
#include "r2r/control/closed_detector.hpp"
#include "r2r/control/measurement_chain.hpp"
#include "r2r/control/timeline.hpp"
#include "r2r/model/rho.hpp"
#include "r2r/model/theta.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {

// One problem in a config file: which file, where, which key, what was wrong and what was expected.
struct ConfigError {
  std::string file;
  int line = 0;      // 1-based; 0 when the problem is not at one place (e.g. a missing file)
  int column = 0;    // 1-based
  std::string key;   // dotted path, e.g. "timeline.t_p"
  std::string message;
  std::string str() const;  // "file:line:column: key: message"
};

// Where a key was written: 1-based line and column in `Config::source`.
struct ConfigPosition {
  int line = 0;
  int column = 0;
};

// Which device the simulator plays: the nominal one, explicit ρ, or device `index` of seed `seed` (§8).
struct DeviceSpec {
  enum class Kind { nominal, rho, seeded };
  Kind kind = Kind::nominal;
  Rho rho;                    // used when kind == rho (stops always from here)
  std::uint64_t seed = 0;     // used when kind == seeded
  std::uint64_t index = 0;
  Rho resolve() const;        // the device's ρ
  // "" when the resolved ρ is physical; else one "key: message" per line (keys "rho.m", "z_max", ...).
  std::string validate() const;
};

// A strategy selection: id plus its own options, passed to the plugin verbatim as YAML text.
struct StrategySpec {
  std::string id = "nelder_mead";
  std::string options_yaml;   // "" or a YAML mapping, e.g. "impact: first\n"
  std::vector<int> adapted;   // θ components adapted (1-based); empty: the mapping's default
  double bound_lower = defaults::kBoundLower;
  double bound_upper = defaults::kBoundUpper;
  double initial_step = defaults::kSimplexStep;
  // "" when usable under `mapping` and the model; else one "key: message" per line (keys "id", "adapted[2]",
  // "bounds", ...).
  std::string validate(Mapping mapping, const ModelOptions& model = {}) const;
};

struct Config {
  std::string source;          // the file it came from ("" when built in code)
  DeviceSpec device;
  Timeline timeline;
  Mapping mapping = Mapping::paper;
  ModelOptions model;          // the controller's model: §3, or extended with the eddy loop θ10 (§11)
  MeasurementChainOptions chain;  // model.chain: the sensor and driver stages in the model (off: §3 bit for bit)
  SupplyLimits supply;
  PullIn pull_in;
  Actuation actuation = Actuation::voltage;  // what the driver is handed: the voltage, or u_ff and x3_ref
  // The armature reading's model: the identified one (r2rd always), or the profile's θ̂ (the experiment tools'
  // records as they were before the identified reading).
  ReadingSource reading = ReadingSource::identified;
  SimOptions plant;            // integrator, contact, sensor, noise keys
  StrategySpec strategy;
  std::vector<StrategySpec> strategies;  // experiment: several strategies side by side (may be empty)
  AdequacyOptions adequacy;    // the model-adequacy alarm (§11); sigma NaN: the plant's sensor, else estimated
  // The options the alarm runs with on this config's simulated plant: adequacy.sigma if given, else the
  // configured sensor noise (σ and the ADC step; none: the numerical floor).
  AdequacyOptions adequacy_for_simulator() const;
  // Sections owned by other tools (daemon, montecarlo, ...), as YAML text, for them to parse with the same
  // reader. Top-level keys not known to any tool are rejected.
  std::map<std::string, std::string> sections;
  int section_line(const std::string& name) const;  // line of a section in `source`, 0 if absent
  std::map<std::string, int> section_lines;
  // Where each key was written (dotted, e.g. "timeline.t_p", "strategy.adapted[2]"); empty when built in code.
  std::map<std::string, ConfigPosition> positions;
  // The key's position, else that of its nearest written parent ("timeline"), else {0, 0}.
  ConfigPosition position(const std::string& dotted_key) const;

  // Every range and cross-field problem (each struct's validate() plus checks across sections, e.g.
  // pull_in.rated_voltage <= supply.u_max), positioned through `positions`; empty when consistent.
  std::vector<ConfigError> validate() const;
};

struct ConfigLoad {
  Config config;
  std::vector<ConfigError> errors;  // empty on success
  bool ok() const { return errors.empty(); }
  std::string message() const;      // every error, one per line
};

// Top-level sections that tools other than the core own; `sections` keeps them verbatim.
const std::vector<std::string>& extension_sections();

// Every key the loader accepts, dotted ("device.rho.m", "plant.contact.restitution"), sections included.
// The elements of `strategies` have the keys of `strategy`; extension sections are listed by name only.
const std::vector<std::string>& config_keys();

// Never throw: every problem (I/O, syntax, type, unknown key, range, consistency) is in ConfigLoad::errors,
// sorted by line. On errors the config holds the defaults for the keys that failed.
ConfigLoad load_config_file(const std::string& path);
ConfigLoad load_config_string(const std::string& yaml, const std::string& source_name = "<string>");

}  // namespace r2r
