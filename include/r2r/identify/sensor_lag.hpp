// The total lag between the voltage and the sensed current, from the held-open pre-flux (docs/results/
// identification.md, "The lag"). The profiles of §5 start smoothly (u ~ t³, i ~ t⁴: no voltage step, and the
// current of the first samples is ~1e-9 A), so no step response shows a delay or a filter. What the pre-flux
// shows is a time shift: a sensor delay of d samples, a first-order anti-alias filter of time constant τ_f and a
// driver lag τ_u each read, to first order, i(t − δ) ≈ g(λ) − δ g'(λ) λ̇ with δ = d/f_s + τ_f + τ_u
// (g(λ) = λ (θ8 + θ5/(1 − λ/θ6)) the held-open current, g' its slope). So only their sum δ is seen, and it
// is seen as a current proportional to λ̇, the form of the eddy loop's θ10 λ̇: −δ ḡ' is a negative θ10.
// The two differ only through the variation of g' over the segment (~25 % from 0.2 to 0.7 of the open balance
// flux), so:
//   - with θ10 known to be 0 (a laminated core: no eddy loop in the model), δ is the least-squares coefficient of
//     −g'(λ) λ̇ beside θ8 and θ5: identified;
//   - with θ10 free, δ and θ10 are fitted together and the fit says how well the segment separates them: its 1σ
//     of δ from the sensor's noise (σ̂ from the samples' second differences, floored at `noise_floor`, the
//     model's own error); above `max_uncertainty` the lag is "not identifiable", never a value.
// A lag fitted below −max(3σ, max_uncertainty) is not identifiable either: no sensor leads the current, and an
// eddy loop the model takes for θ10 = 0 reads so. An eddy loop too weak to drive the lag negative is not caught
// (ε = 0.001 takes ~1.7 µs off the lag: ε/R over g' ≈ 11.7 H⁻¹): the θ10 = 0 case is for an iron known to have
// none. A fit whose residual exceeds `max_residual` is not identifiable (the model lacks something: an
// undescribed drop reads as a lag).
#pragma once

#include <limits>
#include <span>

#include "r2r/model/theta.hpp"

namespace r2r {

struct SensorLagOptions {
  double min_flux_share = 0.2;  // the held-open samples, as the reading model takes them (reading_model.hpp), 1
  double max_flux_share = 0.7;
  int min_samples = 8;
  double max_uncertainty = 1e-6;  // s: a 1σ above this is "not identifiable" (a tenth of a 100 kHz sample)
  // A: the least noise the uncertainty assumes (the model's own error on a quiet sensor: the held-open fit
  // explains the current to ~1e-7 A in class, to a few µA on the effects it lacks).
  double noise_floor = 2e-6;
  // A: a fit that leaves more than this rms (once its 1σ is within bounds) lacks something the lag cannot be told
  // from: an undescribed driver drop reads as a lag (0.1 V as +6.5 µs at 1.7 µA rms, 0.5 V as +26 µs at 6.8 µA),
  // where sensor lags up to 13 µs leave below 0.7 µA.
  double max_residual = 3e-6;
};

struct SensorLag {
  bool identifiable = false;  // lag is a value within max_uncertainty
  double lag = std::numeric_limits<double>::quiet_NaN();          // δ, s (when identifiable)
  double uncertainty = std::numeric_limits<double>::quiet_NaN();  // its 1σ, s (when the fit was made)
  double theta10 = 0.0;       // the eddy conductance fitted beside it (θ10 free), S
  double residual = std::numeric_limits<double>::quiet_NaN();  // rms of the fit, A
  double noise = std::numeric_limits<double>::quiet_NaN();     // σ̂ of the samples, A
  int samples = 0;            // held-open samples used
  const char* why_not = "";   // when not identifiable
};

// u: the voltage the coil was given over [t_k, t_k+1), i: the sampled current (A, offset and gain removed),
// R_hat (Ω), f_s (Hz); `nominal`: θ_nom (the held-open bound's balance flux), `theta`: θ5, θ6, θ8 to start from
// (the reading model's); `eddy`: θ10 is free (the iron may have an eddy loop).
SensorLag identify_sensor_lag(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                              const Theta& nominal, const Theta& theta, bool eddy,
                              const SensorLagOptions& options = {});

}  // namespace r2r
