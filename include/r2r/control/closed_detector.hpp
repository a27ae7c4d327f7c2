// Whether the armature is held closed at the end of the window, from what a driver has: the voltage it applied,
// the current it sampled and R̂ (no position sensor). The coil equation u = R i + λ̇ holds whatever happens
// inside the iron (eddy currents included), so the flux is λ̂ = ∫ (u − R̂ i) dt from rest. The magnetic
// relation of §3, i = x3 (x1 + θ5/(1 − x3/θ6)), holds at every instant (held or moving), so the measured
// current and λ̂ give the reluctance x1 = i/λ̂ − θ5/(1 − λ̂/θ6) and with it the gap as a fraction of the stroke,
// (x1 − θ9)/(θ8 − θ9): 0 at the closed stop, 1 at the open one. Closed when that fraction is below
// `closed_fraction`. The decision is made in the gap, not in flux: at the hold current the flux of an armature
// half-way (0.46 of the stroke) is already 60 % of the way from the open armature's flux to the closed one's.
#pragma once

#include <span>
#include <string>

#include "r2r/model/theta.hpp"

namespace r2r {

struct ClosedDetection {
  bool closed = false;
  bool known = false;       // false when the detector cannot tell (non-finite data, no positive current or flux)
  double lambda_end = 0.0;  // λ̂ over the last samples, Wb
  double i_end = 0.0;       // the current over the last samples, A
  double x1 = 0.0;          // the reluctance x1 = R_g0 + k_g z those give, H⁻¹
  double gap = 0.0;         // (x1 − θ9)/(θ8 − θ9): the gap as a fraction of the model's stroke, 1
};

// Which magnetic model the armature reading at t_f goes through (config key `reading`, docs/strategies.md "The
// armature reading"): `identified`, the model identified from the held-open segments (ReadingModel), "not known"
// until it is trusted, whatever strategy runs (the default; r2rd always reads so); `profile`, the θ̂ the profile
// was computed from (the experiment tools' records as they were before: R2R-DM's soft landings read open).
enum class ReadingSource { profile, identified };
const char* to_string(ReadingSource r);
bool parse_reading_source(const std::string& s, ReadingSource* out);

struct ClosedDetectorOptions {
  int tail = 32;                 // λ̂ and i averaged over the last `tail` samples (the held phase)
  double closed_fraction = 0.1;  // closed below this gap fraction (100 µm of a 1 mm stroke; docs/strategies.md)
};

// u: the applied voltage u_k, held over [t_k, t_k+1) (V); i: the sampled current i(t_k) (A); R_hat (Ω), best
// the one measured after this operation's hold with the same sensor (its gain then cancels); f_s (Hz); theta:
// the model's θ̂ (θ5, θ6, θ8, θ9 are used). λ̂ integrates u − R̂ i with the current taken linear between
// samples.
ClosedDetection detect_closed(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                              const Theta& theta, const ClosedDetectorOptions& options = {});

}  // namespace r2r
