// The validate() methods of the model's measurement chain (control/measurement_chain.hpp), with the YAML key
// names under model.chain and the ranges of docs/config.md: those of the simulated plant's stages
// (effects_validate.cpp), so that every plant the simulator can play has a chain the model can describe.
#include <string>

#include "problems.hpp"
#include "r2r/control/measurement_chain.hpp"

namespace r2r {

namespace {

using config_detail::Problems;

constexpr double kMinGain = 0.5, kMaxGain = 1.5;  // driver and sensor gains, 1
constexpr double kMaxDrop = 5.0;                  // V_d, V
constexpr double kMaxLag = 1e-3;                  // τ_u, s (the window is 8 ms)
constexpr double kMaxOffset = 0.1;                // |offset|, A
constexpr double kMaxCutoff = 1e7;                // f_c, Hz
constexpr double kMinQ = 0.1, kMaxQ = 10.0;       // the second-order filter's Q, 1
constexpr double kMaxDelay = 100.0;               // samples

}  // namespace

std::string ChainSensorOptions::validate() const {
  Problems p;
  p.in_interval("gain", gain, kMinGain, kMaxGain, "");
  p.in_interval("offset", offset, -kMaxOffset, kMaxOffset, "A");
  p.in_interval("cutoff", cutoff, 0.0, kMaxCutoff, "Hz");
  if (order != 1 && order != 2) p.add("order", "must be 1 or 2, got " + std::to_string(order));
  p.in_interval("q", q, kMinQ, kMaxQ, "");
  p.in_interval("delay", delay, 0.0, kMaxDelay, "samples");
  return p.str();
}

std::string ChainDriverOptions::validate() const {
  Problems p;
  p.in_interval("gain", gain, kMinGain, kMaxGain, "");
  p.in_interval("drop", drop, 0.0, kMaxDrop, "V");
  p.in_interval("lag", lag, 0.0, kMaxLag, "s");
  return p.str();
}

std::string MeasurementChainOptions::validate() const {
  Problems p;
  p.add_prefixed("current_sensor.", current_sensor.validate());
  p.add_prefixed("driver.", driver.validate());
  return p.str();
}

}  // namespace r2r
