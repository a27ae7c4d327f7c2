// A generic description of voltage → sensed current at a held armature, against which the parametric model is
// checked (docs/strategies.md "Model adequacy", the held-segment check).
//
// Two segments, each fitted on its own: the held-open pre-flux, the reading model's samples
// (identify/reading_model.hpp: from rest until λ̂ = ∫ (u − R̂ i) dt reaches max_flux_share of the nominal open
// balance flux, above min_flux_share of it), and, where the caller knows the armature is held closed, the hold to
// the end of the window (its flux ramp excites what lies between the voltage and the reading). With
// λ = λ̂ − V_d t (from the samples up to the previous one) and x = λ/θ6 (θ6 and V_d the reading model's):
//   parametric: i = c1 λ + c2 λ/(1 − x) + c3 x²/(1 − x)² + c4 (u − V_d) + c5 + c6 t + c7 t/(1 − x)²
//     the model of §3 with the extended model's eddy term (i (1 + θ10 R) = g(λ) + θ10 (u − V_d) exactly), its
//     linearisation in θ6 (c3) and in V_d (c6, c7), and a constant: 7 parameters, least squares;
//   generic: the same, plus the four dynamic regressors (λ, the saturation term, its θ6 derivative, u − V_d)
//     through each of `order` first-order low-pass filters (1.5, 6, 24 samples): 7 + 4·order parameters.
// The generic one nests the parametric one, so on a plant the parametric form describes (SSE_p − SSE_g)/σ² is χ²
// with (p_g − p_p) degrees of freedom per segment, and F = (SSE_p − SSE_g)/(dof·σ²) is ~1. Linear dynamics between
// the voltage and the sensed current the parametric form was not told about (an eddy loop with its own
// inductance, two loops, a sensor's filter, a driver's lag) is a combination of filtered regressors up to a
// short-lag error, which the generic one explains and the parametric one cannot: F ≫ 1. The filters start from
// rest at t = 0 (no current, no flux before the profile), so their state over the segments is exact.
#pragma once

#include <cstddef>
#include <limits>
#include <span>

#include "r2r/model/theta.hpp"

namespace r2r {

// §5: the open stop's balance flux of θ (where ½ θ4 x3² meets the spring's preload), Wb; NaN where none exists.
double open_balance_flux(const Theta& theta);

struct HeldDescriptionOptions {
  double min_flux_share = 0.2;  // the reading model's held-open samples (ReadingModelOptions)
  double max_flux_share = 0.7;
  int order = 2;                // filters per regressor, 1..3
  int min_samples = 30;         // a segment with fewer samples is not fitted (the generic fit has up to 19 parameters)
};

struct HeldComparison {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool known = false;           // enough finite held samples, both fits solved
  int samples = 0;              // held samples used (both segments)
  int samples_open = 0, samples_closed = 0;
  int parameters_parametric = 7;  // per segment
  int parameters_generic = 0;     // per segment
  double sse_parametric = kNaN;  // A², over the samples
  double sse_generic = kNaN;
  double rms_parametric = kNaN;  // A
  double rms_generic = kNaN;
  double sigma = kNaN;          // σ̂ of the held current (second differences, robust; the larger segment's), A
  double sigma_fit = kNaN;      // √(SSE_g/(n − p_g)) over both segments: the noise the generic fit leaves, A
  // F = (SSE_p − SSE_g)/((p_g − p_p)·σ_F²), σ_F = max(sigma_fit, the noise floor given to compare_held), the
  // nested F test: ~1 where the parametric form describes the held current, ≫ 1 where the generic one explains
  // what it cannot.
  double F = kNaN;
};

// `x3_bal_open`: the nominal open balance flux, Wb (the held-open bound); `theta6`, `drop`: the reading model's
// θ6 (Wb) and V_d (V); `noise_floor`: the lowest σ the comparison is made with, A; `hold_from`: the first sample
// of a held-closed segment to the end of the window (an armature read closed: the hold), −1 for none. Not known on non-finite input,
// a non-positive R̂, f_s or θ6, or fewer than min_samples held samples.
HeldComparison compare_held(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                            double x3_bal_open, double theta6, double drop, double noise_floor, int hold_from = -1,
                            const HeldDescriptionOptions& options = {});

}  // namespace r2r
