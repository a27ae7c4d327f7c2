// Test plants whose effects are of forms neither the model nor the product's simulator offers (they live with
// the tests, not in `plant.effects`): the simulated relay of a DeviceRun wrapped in stages of this file's own.
//   - a driver with two real poles (τ1, τ2) between the command and the coil: the coil gets the command through
//     H(s) = 1/((1 + s τ1)(1 + s τ2)), integrated exactly per sample for a held command (the simulator's driver
//     lag is one pole; the model has none);
//   - a sensor with a resonant second-order low-pass (f0, ζ; the simulator's anti-alias filters are first or
//     critically damped, and none rings), discretised by the bilinear transform at f_s;
//   - a sensor that saturates: reading = i (1 − β |i|) (the simulator's sensor is linear in i).
// The ground truth (z, v_c) stays the simulated relay's, so the metrics are the position's. The capture's R̂ is
// recomputed as a driver would measure it through this sensor: u_hold over the settled sensed current.
#pragma once

#include <cmath>
#include <memory>
#include <vector>

#include "r2r/experiment/device_run.hpp"

namespace r2r::testing {

struct OutOfClass {
  double driver_tau1 = 0.0, driver_tau2 = 0.0;  // s (0: no pole)
  double sensor_f0 = 0.0, sensor_zeta = 0.3;    // Hz (0: no filter)
  double sensor_beta = 0.0;                     // 1/A
};

// One pole per sample for a held input: y_{k+1} = a y_k + (1 − a) x_k, a = exp(−T/τ); y_k is what the next
// stage holds over [t_k, t_k+1) (its mean would differ by a fraction of a sample's step).
inline std::vector<double> pole(const std::vector<double>& x, double tau, double f_s) {
  if (!(tau > 0.0)) return x;
  const double a = std::exp(-1.0 / (tau * f_s));
  std::vector<double> y(x.size());
  double s = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double mean = s * (1.0 - a) * tau * f_s + x[k] * (1.0 - (1.0 - a) * tau * f_s);  // mean over the sample
    y[k] = mean;
    s = a * s + (1.0 - a) * x[k];
  }
  return y;
}

// The resonant sensor: bilinear biquad low-pass, unit DC gain, from rest.
inline std::vector<double> resonant(const std::vector<double>& x, double f0, double zeta, double f_s) {
  if (!(f0 > 0.0)) return x;
  const double w = 2.0 * M_PI * f0, c = 2.0 * f_s;  // prewarping is not needed: the filter is the test's own
  const double a0 = c * c + 2.0 * zeta * w * c + w * w;
  const double b0 = w * w / a0, b1 = 2.0 * b0, b2 = b0;
  const double a1 = (2.0 * w * w - 2.0 * c * c) / a0, a2 = (c * c - 2.0 * zeta * w * c + w * w) / a0;
  std::vector<double> y(x.size());
  double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    y[k] = b0 * x[k] + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1, x1 = x[k], y2 = y1, y1 = y[k];
  }
  return y;
}

// A DeviceRun whose relay is played through the stages above.
class OutOfClassRun {
 public:
  OutOfClassRun(std::unique_ptr<DeviceRun> run, const OutOfClass& fx, double f_s)
      : run_(std::move(run)), fx_(fx), f_s_(f_s) {}

  StrategyStatus step(OperationRecord* record) {
    const StrategyStatus ask = run_->begin_step();
    const std::vector<double>& cmd = run_->last_planned().profile.u;
    const std::vector<double> u = pole(pole(cmd, fx_.driver_tau1, f_s_), fx_.driver_tau2, f_s_);
    Capture* c = run_->capture();
    PlantFault fault = run_->plant().execute(u, run_->operation(), c);
    if (fault.ok) {
      // The settled hold current the simulated sensor saw (R̂ = u_hold / i), through this sensor.
      const double u_hold = cmd.back();
      const double settled = std::isfinite(c->R_hat) && c->R_hat > 0.0 ? u_hold / c->R_hat : NAN;
      for (double& i : c->i) i *= 1.0 - fx_.sensor_beta * std::abs(i);
      c->i = resonant(c->i, fx_.sensor_f0, fx_.sensor_zeta, f_s_);
      if (std::isfinite(settled) && settled > 0.0) c->R_hat = u_hold / (settled * (1.0 - fx_.sensor_beta * settled));
    }
    return run_->end_step(ask, fault, record);
  }
  DeviceRun& run() { return *run_; }

 private:
  std::unique_ptr<DeviceRun> run_;
  OutOfClass fx_;
  double f_s_;
};

}  // namespace r2r::testing
