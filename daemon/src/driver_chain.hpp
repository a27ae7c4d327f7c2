// The measurement chain a driver reports in its hello (docs/driver-protocol.md, "The driver's chain") against
// r2rd's config: checked against the model.chain ranges, then used for what the config does not set itself.
#pragma once

#include <string>

#include "driver_protocol.hpp"
#include "r2r/config/config.hpp"

namespace r2r::daemon {

// "" when every value of `chain` is NaN (not known) or usable as model.chain.<name>; else what is wrong with
// the first bad one, naming the field and its value: "current_sensor.cutoff = -5 Hz: must be in [0, 1e7] Hz,
// got -5". `samples`: the window, which a delay must be shorter than.
std::string check_hello_chain(const proto::HelloChain& chain, int samples);

// The chain the model uses: each model.chain key written in `config` (its positions) as written, else the
// hello's value when known, else the config's default. `sources` (optional) gets one "name=config|driver" per
// stage value that is not at its default, space-separated ("" when every stage is at identity).
MeasurementChainOptions chain_in_use(const Config& config, const proto::HelloChain& hello, std::string* sources);

}  // namespace r2r::daemon
