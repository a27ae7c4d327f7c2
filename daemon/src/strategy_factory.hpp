// Creating the daemon's strategy from a config and a selection: find the plugin by id, build the problem,
// create the instance, and fingerprint the problem so that a saved state is only loaded into the problem it
// was saved for.
#pragma once

#include <optional>
#include <string>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"

namespace r2r::daemon {

struct MadeStrategy {
  std::optional<StrategyInstance> instance;
  std::string fingerprint;  // of the problem (8 hex digits)
  std::string version;      // the plugin's
  std::string file;         // the plugin's file (which of the search path's directories it came from)
  std::string error;        // why not, when !instance
  std::string error_key;    // the config key it is about: strategy.id (no such plugin) or strategy.options
  bool ok() const { return instance.has_value(); }
};

MadeStrategy make_strategy(const Config& config, const StrategySpec& spec);
// The problem the daemon gives a strategy under `config` (the device seed seeds the strategy).
StrategyProblem daemon_problem(const Config& config, const StrategySpec& spec);
std::string problem_fingerprint(const StrategyProblem& p);

}  // namespace r2r::daemon
