// What changed between two configs, for SIGHUP: which parts the worker must rebuild at the boundary, and which
// changes a running daemon cannot take (they need a restart; the reload is then refused as a whole).
#pragma once

#include <string>
#include <vector>

#include "daemon_options.hpp"
#include "r2r/config/config.hpp"

namespace r2r::daemon {

bool same_timeline(const Timeline& a, const Timeline& b);
bool same_supply(const SupplyLimits& a, const SupplyLimits& b);
bool same_pull_in(const PullIn& a, const PullIn& b);
// Device, timeline, pull-in and simulator options: whether the simulated relay must be rebuilt.
bool same_sim_plant(const Config& a, const Config& b);

// Changes a reload cannot apply, one sentence each ("daemon.plant: sim -> socket needs a restart").
std::vector<std::string> restart_only_changes(const Config& a, const DaemonOptions& ao, const Config& b,
                                              const DaemonOptions& bo);

}  // namespace r2r::daemon
