// The host side of strategy plugins: find a plugin by id, create a strategy, ask/tell it.
//
//   PluginLoad found = find_strategy("nelder_mead");            // build/lib/r2r/plugins, R2R_PLUGIN_PATH
//   if (!found.ok()) die(found.error.message);
//   StrategyCreate made = StrategyInstance::create(*found.plugin, problem);
//   if (!made.ok()) die(made.error.message);                    // e.g. "unknown option 'x' ... allowed: ..."
//   StrategyInstance& s = *made.instance;
//   s.ask(&theta_hat); ...operate...; s.tell(observation);
#pragma once

#include "r2r/adapt/observation.hpp"
#include "r2r/adapt/plugin_error.hpp"
#include "r2r/adapt/plugin_loader.hpp"
#include "r2r/adapt/strategy_instance.hpp"
#include "r2r/adapt/strategy_problem.hpp"
