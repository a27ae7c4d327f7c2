// Wall time spent inside the strategy (ask, tell and best: the adaptation law's share of an operation), measured
// at the plugin boundary: timed() returns a copy of a loaded plugin whose C table forwards every call to the real
// one through a clock. DeviceRun then drives the strategy as usual and the runner reads the clock per operation.
//
// The forwarding table is process-wide (a C function pointer carries no context): one timed plugin at a time,
// driven from one thread, which is what `r2r-sim run` does.
#pragma once

#include "r2r/adapt/plugin_loader.hpp"

namespace r2r::sim {

// The seconds spent in the timed plugin's ask, tell and best calls since the last take().
double take_strategy_seconds();

// `plugin` with its calls timed. The result stays valid for the life of the process; calling timed() again
// re-targets the table (any instance of the previous plugin would then forward to the new one: do not mix).
StrategyPlugin timed(const StrategyPlugin& plugin);

}  // namespace r2r::sim
