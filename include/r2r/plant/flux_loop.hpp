// Flux-tracking actuation (docs/model.md "Flux actuation"): the driver closes a fast loop on the coil's flux
// linkage and r2r feeds it the flat reference x3_ref (§3) with the feedforward u_ff. The stage sits in front of
// the driver stage of §11.5 (plant/driver.hpp) and runs once per sample at f_s (h = 1/f_s):
//
//   u_k = clip(u_ff,k + K_p e_k + K_i I_k),   e_k = x3_ref,k − λ̂_k,   I_k = I_{k−1} + h e_k
//
// (the integral holds while the output is beyond a rail in the direction of e_k: anti-windup by conditional
// integration). λ̂ is the coil equation λ̇ = u − R i integrated from the voltage the driver measured at its
// output over each sample (v_j) and the sensed coil current (i_j) with the driver's R̂. The current is known at
// the sample instants only, and the sample of t_k is taken just after u_k is applied (§11.1: i(t_k⁺), which
// jumps with u_k under eddy currents), so u_k can use the samples up to i_{k−1}:
//
//   Λ_j  = Λ_{j−1} + h v_{j−1} − R̂ h (i_{j−1} + i_j)/2              (completed intervals: trapezoid)
//   λ̂_k = Λ_{k−1} + h v_{k−1} − R̂ h (3 i_{k−1} − i_{k−2})/2          (the interval ending at t_k: its end
//                                                                        current extrapolated)
//
// R̂ errors and the sampling make λ̂ drift, as on a real driver: λ − λ̂ = (R̂ − R) ∫ i dt plus the trapezoid's
// O(h²), the eddy current's jump in the sample i(t_k⁺) (ε h (v_{k−1} − v_0)/(2(1 + ε)), docs/model.md) and
// whatever the current sensor adds (its filter and delay lag the current).
//
// The stage is usable alone: it is the arithmetic a flux-tracking driver runs, given its samples.
#pragma once

#include <span>
#include <string>

#include "r2r/control/timeline.hpp"
#include "r2r/plant/driver.hpp"

namespace r2r {

// What r2r asks the driver to track: `voltage` plays the profile's u_k as it is (the case study); `flux` hands
// the driver u_ff,k and x3_ref,k and the driver's flux loop forms u_k.
enum class Actuation { voltage, flux };
const char* to_string(Actuation a);
bool parse_actuation(const std::string& s, Actuation* out);

struct FluxLoopOptions {
  double kp = defaults::kFluxLoopKp;  // K_p, V/Wb = 1/s
  double ki = defaults::kFluxLoopKi;  // K_i, V/(Wb·s) = 1/s²
  // "" when usable at sample period dt (s); else "key: message" lines (keys kp, ki). The discrete loop's error
  // decays by (1 − h K_p) per sample: K_p h must lie in [0, 1] (beyond 1 it overshoots every sample).
  std::string validate(double dt) const;
};

// The mean over [t0, t0 + h) of the voltage the driver stage applies (the lag's exponential, clipped), V: what
// the driver's output-voltage measurement reports for the interval.
double interval_mean(const AppliedVoltage& a, double t0, double h);

// The loop with its state (Λ, the last samples, the integral). One per plant; reset() at the start of every
// operation. Per sample: command() forms u_k, then advance() takes what the interval measured.
class FluxLoop {
 public:
  FluxLoop(const FluxLoopOptions& options, const SupplyLimits& supply, double dt)
      : o_(options), supply_(supply), h_(dt) {}

  // The start of an operation: the coil is at rest (λ = 0, so λ̂_0 = 0); R̂ is the driver's resistance, Ω.
  void reset(double R_hat) {
    R_hat_ = R_hat;
    Lambda_ = integral_ = 0.0;
    v_prev_ = i_prev_ = i_prev2_ = 0.0;
    seen_ = 0;
    clipped_ = 0;
  }

  // λ̂_k: the estimate at the next sample instant from the samples up to i_{k−1}, Wb.
  double lambda_hat() const {
    if (seen_ == 0) return 0.0;
    const double i_end = seen_ >= 2 ? 2.0 * i_prev_ - i_prev2_ : i_prev_;  // i_k, extrapolated
    return Lambda_ + h_ * v_prev_ - R_hat_ * h_ * 0.5 * (i_prev_ + i_end);
  }

  // u_k from the feedforward u_ff,k (V) and the reference x3_ref,k (Wb). With K_p = K_i = 0 it is u_ff itself
  // (clipped), bit for bit: flux actuation without feedback is voltage actuation.
  double command(double u_ff, double x3_ref) {
    const double e = x3_ref - lambda_hat();
    double integral = integral_ + h_ * e;
    double v = u_ff + o_.kp * e + o_.ki * integral;
    // Anti-windup: while the output is beyond a rail and the error pushes it further, the integral holds.
    if ((v > supply_.u_max && e > 0.0) || (v < supply_.u_min && e < 0.0)) {
      integral = integral_;
      v = u_ff + o_.kp * e + o_.ki * integral;
    }
    integral_ = integral;
    const double u = v > supply_.u_max ? supply_.u_max : (v < supply_.u_min ? supply_.u_min : v);
    if (u != v) ++clipped_;
    return u;
  }

  // After sample k: the voltage measured over [t_k, t_k+1) (V) and the sensed current of t_k (A).
  void advance(double v_measured, double i_sampled) {
    if (seen_ > 0) Lambda_ += h_ * v_prev_ - R_hat_ * h_ * 0.5 * (i_prev_ + i_sampled);
    v_prev_ = v_measured;
    i_prev2_ = i_prev_;
    i_prev_ = i_sampled;
    ++seen_;
  }

  double integral() const { return integral_; }  // I, Wb·s
  int clipped() const { return clipped_; }       // samples of this operation whose u_k hit a rail
  double R_hat() const { return R_hat_; }
  const FluxLoopOptions& options() const { return o_; }

 private:
  FluxLoopOptions o_;
  SupplyLimits supply_;
  double h_;
  double R_hat_ = 0.0;
  double Lambda_ = 0.0;                           // Λ at the last sample taken, Wb
  double v_prev_ = 0.0, i_prev_ = 0.0, i_prev2_ = 0.0;  // v and i of the last two samples, V, A
  long seen_ = 0;                                 // samples taken this operation
  double integral_ = 0.0;
  int clipped_ = 0;
};

}  // namespace r2r
