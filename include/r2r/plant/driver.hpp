// The driver stage of the simulated plant (case study §11.5): the command u_k becomes the voltage that reaches
// the coil. gain (supply sag), then the bridge's drop u − sign(i)·V_drop, then a first-order lag τ_u, then the
// supply's clipping (§5). Off by default; off, the applied voltage is the command itself (bit for bit).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

#include "r2r/control/timeline.hpp"

namespace r2r {

struct DriverOptions {
  double gain = 1.0;  // output / command (supply sag < 1), 1
  double drop = 0.0;  // V_drop of the bridge, subtracted in the direction of the coil current, V
  double lag = 0.0;   // τ_u of the output's first-order lag, s (0: none)
  bool active() const { return gain != 1.0 || drop != 0.0 || lag != 0.0; }
  // "" when usable; else "key: message" lines (keys gain, drop, lag).
  std::string validate() const;
};

// The applied voltage over one interval starting at t0: constant, or (with a lag) the exponential approach
// u(t) = clamp(target + (u(t0) − target) e^{−(t − t0)/τ_u}, u_min, u_max). The integrators evaluate it at their
// stage times; without a lag at() is the constant `target`, so the ideal plant sees exactly the command.
struct AppliedVoltage {
  double target = 0.0;   // V
  double offset = 0.0;   // lag state minus target at t0, V
  double t0 = 0.0;       // s
  double inv_tau = 0.0;  // 1/τ_u, 1/s; 0: constant
  double u_min = 0.0, u_max = 0.0;  // the supply (lag only), V
  double at(double t) const {
    if (inv_tau == 0.0) return target;
    return std::clamp(target + offset * std::exp(-(t - t0) * inv_tau), u_min, u_max);
  }
  static AppliedVoltage constant(double u) {
    AppliedVoltage a;
    a.target = u;
    return a;
  }
};

// The stage with its state (the lag's output). One per plant; reset() at the start of every operation.
// A driver that needs the sensed current at t_k (flux tracking) is another command source in front of it.
class Driver {
 public:
  Driver(const DriverOptions& options, const SupplyLimits& supply) : o_(options), supply_(supply) {}

  void reset() { lag_state_ = 0.0; }  // at rest: no voltage

  // The voltage over [t_k, t_k + dt) for command u_cmd while the coil carries current i (its sign picks the
  // drop: the current the bridge conducts when it switches to the new sample).
  AppliedVoltage apply(double u_cmd, double i, double t_k, double dt) {
    if (!o_.active()) return AppliedVoltage::constant(u_cmd);
    const double sign = i > 0.0 ? 1.0 : (i < 0.0 ? -1.0 : 0.0);
    const double x = o_.gain * u_cmd - sign * o_.drop;
    if (o_.lag <= 0.0) return AppliedVoltage::constant(std::clamp(x, supply_.u_min, supply_.u_max));
    AppliedVoltage a;
    a.target = x;
    a.offset = lag_state_ - x;
    a.t0 = t_k;
    a.inv_tau = 1.0 / o_.lag;
    a.u_min = supply_.u_min;
    a.u_max = supply_.u_max;
    lag_state_ = x + a.offset * std::exp(-dt * a.inv_tau);  // the lag's (unclipped) state at t_k + dt
    return a;
  }
  // The settled voltage for a constant command (the R̂ measurement after the hold), V.
  double steady(double u_cmd, double i) const {
    if (!o_.active()) return u_cmd;
    const double sign = i > 0.0 ? 1.0 : (i < 0.0 ? -1.0 : 0.0);
    return std::clamp(o_.gain * u_cmd - sign * o_.drop, supply_.u_min, supply_.u_max);
  }
  const DriverOptions& options() const { return o_; }

 private:
  DriverOptions o_;
  SupplyLimits supply_;
  double lag_state_ = 0.0;  // V
};

}  // namespace r2r
