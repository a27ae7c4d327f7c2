// What a capture itself shows of the coil's resistance, to cross-check the R̂ a driver reports
// (docs/driver-protocol.md, "R̂ is checked against the capture"). At the end of the window the voltage is held
// constant (u_hold) and, the armature at rest, the current settles towards u_hold / R as a first-order decay with
// the coil's time constant τ = L/R (~1.6 ms closed, against a 1 ms hold: it need not have settled). The estimate
// takes the window's tail where u is u_hold, its last 4m samples (m ≤ max_block_s f_s, at least min_block_s f_s
// and 4) as four blocks of m with means b0..b3 and differences d_j = b_{j+1} − b_j:
//   settled   d1, d2 within the sensor noise (noise_sigmas σ of a difference of block means, σ read off the tail's
//             second differences), or below near_settled of the current:  i_∞ = b3
//   settling  r_j = d_{j+1}/d_j in (0, r_max] for j = 0, 1 (Aitken's extrapolation, exact for i = i_∞ + A e^{−t/τ}):
//             i_∞ = b3 + d2 r1/(1 − r1), which must agree with b2 + d1 r0/(1 − r0)
// and R_c = u_hold / i_∞, with a relative uncertainty from the noise through the estimate plus the disagreement
// of the two extrapolations. Anything else gives no estimate (r2rd cannot tell): a tail of changing voltage, as
// under a flux loop; too short a hold; a current that is no first-order decay; an uncertainty beyond max_spread.
// A moving armature's EMF can mimic a first-order decay: the pipeline asks only of an armature read closed.
#pragma once

#include <span>

namespace r2r {

struct CaptureResistanceOptions {
  double min_block_s = 0.1e-3;  // s: blocks shorter than this (too little of the hold held) give no estimate
  double max_block_s = 0.4e-3;  // s: the longest block used (the last 4 of them)
  double r_max = 0.9;           // a slower decay between blocks extrapolates noise: no estimate
  double noise_sigmas = 4.0;    // a block difference within this many σ of a block mean is "settled"
  double near_settled = 1e-3;   // block differences below this share of the current: settled, whatever their ratio
  double max_spread = 0.01;     // the estimate's spread (noise, disagreeing extrapolations) beyond this share of
                                // i_∞: no estimate
};

struct CaptureResistance {
  bool known = false;      // an estimate was made
  bool settled = false;    // the current had settled within the noise (else extrapolated)
  double R = 0.0;          // Ω, u_hold / i_∞ (when known)
  double i_inf = 0.0;      // A, the settled current
  double uncertainty = 0.0;  // of R, relative: the sensor noise seen in the tail, through the estimate (0 without)
  int tail = 0;            // samples of the window's tail held at u_hold
  const char* why_not = "";  // when not known
};

// u: the voltage the coil was given over [t_k, t_k+1) (the profile, or a flux loop's applied voltage), i: the
// sampled current (A), f_s (Hz).
CaptureResistance capture_resistance(std::span<const double> u, std::span<const double> i, double f_s,
                                     const CaptureResistanceOptions& options = {});

}  // namespace r2r
