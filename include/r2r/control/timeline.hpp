// The operation timeline of case study §5: pre-flux, motion, hold, on a sample grid.
#pragma once

#include <string>

#include "r2r/defaults.hpp"

namespace r2r {

struct Timeline {
  double t_p = defaults::kPreFluxDuration;           // pre-flux duration, s
  double T = defaults::kMotionDuration;              // motion duration, s
  double t_f = defaults::kWindow;                    // window length, s
  double f_s = defaults::kSampleRate;                // sample rate, Hz
  double margin = defaults::kHoldMargin;             // hold flux margin over balance, 1
  double margin_ramp = defaults::kHoldRampDuration;  // duration of the margin ramp, s

  double t_ref() const { return t_p + T; }           // reference landing time, s
  double dt() const { return 1.0 / f_s; }            // sample period, s
  int samples() const;                               // number of samples in [0, t_f)
  double t(int k) const { return k / f_s; }          // sample instant t_k, s

  // Empty when consistent; otherwise every problem, one per line, naming the key.
  std::string validate() const;
};

struct SupplyLimits {
  double u_min = defaults::kSupplyMin;  // V
  double u_max = defaults::kSupplyMax;  // V
  std::string validate() const;
};

struct PullIn {
  double rated_voltage = defaults::kRatedVoltage;         // V
  double max_duration = defaults::kPullInMaxDuration;     // s, simulator: until held closed, at most this
  double driver_pulse = defaults::kDriverPullInPulse;     // s, real driver: fixed pulse length
  std::string validate() const;
};

}  // namespace r2r
