// The validate() methods of the model's measurement chain (control/measurement_chain.hpp), with the YAML key
// names under model.chain and the ranges of docs/config.md: those of the simulated plant's stages
// (effects_validate.cpp), so that every plant the simulator can play has a chain the model can describe.
#include <string>

#include "problems.hpp"
#include "r2r/control/measurement_chain.hpp"

namespace r2r {

namespace {

using config_detail::format_number;
using config_detail::Problems;

constexpr double kMinGain = 0.5, kMaxGain = 1.5;  // driver and sensor gains, 1
constexpr double kMaxDrop = 5.0;                  // V_d, V
constexpr double kMaxLag = 1e-3;                  // τ_u, s (the window is 8 ms)
constexpr double kMaxOffset = 0.1;                // |offset|, A
constexpr double kMaxCutoff = 1e7;                // f_c, Hz
constexpr double kMinQ = 0.1, kMaxQ = 10.0;       // the second-order filter's Q, 1
constexpr double kMaxDelay = 100.0;               // samples

bool in_interval(Problems* p, const std::string& key, double v, double lo, double hi, const char* unit) {
  if (!p->finite(key, v)) return false;
  if (lo <= v && v <= hi) return true;
  p->add(key, "must be in [" + format_number(lo) + ", " + format_number(hi) + "]" + config_detail::with_unit(unit) +
                  ", got " + format_number(v));
  return false;
}

}  // namespace

std::string ChainSensorOptions::validate() const {
  Problems p;
  in_interval(&p, "gain", gain, kMinGain, kMaxGain, "");
  in_interval(&p, "offset", offset, -kMaxOffset, kMaxOffset, "A");
  in_interval(&p, "cutoff", cutoff, 0.0, kMaxCutoff, "Hz");
  if (order != 1 && order != 2) p.add("order", "must be 1 or 2, got " + std::to_string(order));
  in_interval(&p, "q", q, kMinQ, kMaxQ, "");
  in_interval(&p, "delay", delay, 0.0, kMaxDelay, "samples");
  return p.str();
}

std::string ChainDriverOptions::validate() const {
  Problems p;
  in_interval(&p, "gain", gain, kMinGain, kMaxGain, "");
  in_interval(&p, "drop", drop, 0.0, kMaxDrop, "V");
  in_interval(&p, "lag", lag, 0.0, kMaxLag, "s");
  return p.str();
}

std::string MeasurementChainOptions::validate() const {
  Problems p;
  p.add_prefixed("current_sensor.", current_sensor.validate());
  p.add_prefixed("driver.", driver.validate());
  return p.str();
}

}  // namespace r2r
