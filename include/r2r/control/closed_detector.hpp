// Whether the armature is held closed at the end of the window, from what a driver has: the voltage it applied,
// the current it sampled and R̂ (no position sensor). The coil equation u = R i + λ̇ holds whatever happens
// inside the iron (eddy currents included), so the flux is λ̂ = ∫ (u − R̂ i) dt from rest. The held current of
// §3, i = x3 (x1 + θ5/(1 − x3/θ6)), gives for the measured current the flux a closed armature would carry
// (x1 = θ9) and an open one (x1 = θ8); closed when λ̂ is nearer the first. The decision is made in flux, not
// in reluctance: held closed the core is deep in saturation (x3 ≈ 0.8 θ6), where x1 = i/x3 − θ5/(1 − x3/θ6)
// swings by several H⁻¹ for a 1 % error of λ̂, while the two hypotheses' fluxes stay ~40 % apart.
#pragma once

#include <span>

#include "r2r/model/theta.hpp"

namespace r2r {

struct ClosedDetection {
  bool closed = false;
  bool known = false;        // false when the detector cannot tell (non-finite data, no positive current or flux)
  double lambda_end = 0.0;   // λ̂ over the last samples, Wb
  double lambda_closed = 0.0;  // the flux of a closed armature at the measured current, Wb
  double lambda_open = 0.0;    // the flux of an open armature at the measured current, Wb
  // (λ̂ − λ_open)/(λ_closed − λ_open): 1 closed as the model says, 0 open; closed above 0.5.
  double position = 0.0;
};

// u: the applied voltage u_k, held over [t_k, t_k+1) (V); i: the sampled current i(t_k) (A); R_hat (Ω), best
// the one measured after this operation's hold with the same sensor (its gain then cancels); f_s (Hz); theta:
// the model's θ̂ (θ5, θ6, θ8, θ9 are used). λ̂ integrates u − R̂ i with the current taken linear between
// samples; λ̂ and i are averaged over the last `tail` samples (the held phase).
ClosedDetection detect_closed(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                              const Theta& theta, int tail = 32);

// The flux x3 in (0, θ6) at which the held current x3 (x1 + θ5/(1 − x3/θ6)) equals i (> 0), Wb.
double held_flux(double i, double x1, const Theta& theta);

}  // namespace r2r
