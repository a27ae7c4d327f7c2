// The magnetic model the armature reading uses (docs/strategies.md, "The armature reading"). It is never the
// running strategy's θ̂: a safety function must not depend on the thing whose failure it watches, and a strategy
// may choose a θ̂ that is no model of the current at all (R2R-DM's is chosen for v_c).
//
// θ9 is the nominal model's (a device within ±5 % of nominal moves the reading of a closed armature by up to
// ~2.5 % of the stroke, against a decision threshold of 10 %). θ8 (the open stop's reluctance), θ5 and θ6 (the
// core's saturation) and θ10 (the extended model's eddy conductance) are identified at every operation from the
// samples where the armature is held open whatever was played: from rest until the flux estimate
// λ̂ = ∫ (u − R̂ i) dt reaches `max_flux_share` of the nominal open balance flux x3_bal,open(θ_nom), the magnetic
// force is below max_flux_share² of the spring's preload (0.49 at 0.7; devices vary by ±10 %), so the armature
// cannot have moved. There i = λ (θ8 + θ5/(1 − λ/θ6)) + θ10 λ̇: least squares, linear in (θ8, θ5, θ10) for
// given θ6, which a golden section chooses. A driver's drop V_d is not searched by default (`max_drop`): the R̂
// formed with the command holds it. The model is the median of the last `history` operations' estimates; until
// one operation has been identified it is not known.
//
// Measured (tests/identify/reading_model_test.cpp, docs/strategies.md): on the plant of §2, with eddy currents,
// gap curvature, a sensor gain or filter and a 0.3 V drop, θ5, θ6, θ8 within 1–5 % and the gap read within 0.026
// of the stroke. Under 1 mA of current noise one pre-flux does not decide θ5 and θ6: the fit then takes priors,
// and read() is known only where the model's remaining uncertainty cannot change the verdict (an open armature
// always, a closed one at the hold's flux rarely).
#pragma once

#include <array>
#include <cstddef>
#include <deque>
#include <limits>
#include <span>
#include <vector>

#include "r2r/control/closed_detector.hpp"
#include "r2r/model/theta.hpp"

namespace r2r {

struct ReadingModelOptions {
  double max_flux_share = 0.7;  // held-open samples: λ̂ below this share of x3_bal,open(θ_nom), 1
  double min_flux_share = 0.2;  // and above this one (below it i/λ̂ is dominated by noise and offset), 1
  int min_samples = 8;          // an operation with fewer such samples identifies nothing
  int history = 9;              // the model is the median of this many last operations' estimates
  // |V_d| searched, V; 0: none. A driver forms R̂ with its command (u_hold/i_ss, §5), so R̂ already holds a
  // drop at the hold current: under a constant voltage a drop is then exactly a scaling of λ̂ (θ5, θ8 by c, θ6
  // by 1/c, c = 1 − V_d/u_hold), which one held-open segment cannot tell from the iron (docs/strategies.md).
  double max_drop = 0.0;
  // The model is trusted for the reading when its last fit explains the held-open current to this rms above
  // the sensor's own noise, A: max_residual + noise_factor·σ̂, σ̂ estimated from the same samples (their second
  // differences). On a sensor without noise the fit's residual is the integrator's (~1e-9 A); under white noise
  // of σ a right model's residual is σ·sqrt(1 − 3/n) (n samples, 3 linear parameters).
  double max_residual = 2e-4;
  double noise_factor = 1.5;
  // The priors of the fit where one pre-flux does not decide (under noise): θ5 and θ6 with this relative spread
  // around θ_nom (devices are drawn within ±5 %), the drop V_d with this spread around 0 V. Weighted by σ̂²,
  // they change nothing on a quiet sensor.
  double prior_spread = 0.1;
  double prior_drop = 0.5;
  // A: below this noise the priors are not used and the spread has no floor: a quiet sensor, whose fit is exact
  // in class and within a few µA on the effects the model lacks (a driver's drop: 7 µA rms), against 0.14 mA of
  // a 12-bit ADC's quantisation and 1 mA of the realistic bundle's noise.
  double prior_noise = 5e-5;
  // Under noise the reading allows for at least this relative error of θ5, θ6, θ8: the median of 9 estimates
  // was off by up to 5 % under 1 mA (tests/identify/reading_model_test.cpp), biased as well as scattered.
  double noisy_spread = 0.03;
  // A verdict is known only for a gap within [−outside, 1 + outside] of the stroke: beyond, the model does not
  // describe what it sees (λ̂ driven toward saturation by a driver's drop on a bouncing armature read −1.8 of the
  // stroke), and "closed" there would hide a relay that did not close.
  double outside = 0.25;
};

class ReadingModel {
 public:
  // `nominal`: the nominal model's θ (θ1, θ3, θ4 give the open balance flux; θ5, θ6, θ9 are read as they are).
  explicit ReadingModel(const Theta& nominal, const ReadingModelOptions& options = {});

  // Identifies θ8 from one operation's applied voltage u_k (held over [t_k, t_k+1)), sampled current i_k (A) and
  // R̂ (Ω). Returns whether this operation gave an estimate; non-finite data never does.
  bool identify(std::span<const double> u, std::span<const double> i, double R_hat, double f_s);

  // An identified model exists: the reading can be made.
  bool known() const { return !estimates_.empty(); }
  // Known, and the last fit explained the held-open current within max_residual + noise_factor·σ̂.
  bool trusted() const {
    return known() && residual_rms_ <= options_.max_residual + options_.noise_factor * sigma_;
  }
  double residual_rms() const { return residual_rms_; }  // of the last fit, A
  double noise() const { return sigma_; }                // σ̂ of the last operation's held-open current, A
  // θ with θ8 identified (θ_nom's θ8 until known()).
  const Theta& theta() const { return theta_; }
  // The uncertainty of θ5, θ6, θ8 the reading allows for, as half-widths (H⁻¹, Wb, H⁻¹): half the range of the
  // last estimates once there are three, under noise (above prior_noise) at least noisy_spread of θ_nom; before
  // three, prior_spread of θ_nom under noise, else 0.
  std::array<double, 3> spread() const;

  // The closed detector (control/closed_detector.hpp) on one operation through theta(), known only where every
  // θ within spread() gives the same verdict (the gap is monotonic in θ5, θ6 and θ8: the corners bound it), so
  // that an uncertain model says "not known" rather than "not closed". Not known until trusted().
  ClosedDetection read(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                       const ClosedDetectorOptions& options = {}) const;
  double last_estimate() const { return last_; }
  // The driver's drop V_d (V): the voltage the coil received is the command less this (the current is positive).
  double drop() const { return drop_; }
  // θ10 of the held-open fit (the eddy loop's conductance, S), the median over the same operations: what the
  // current shows of a share proportional to λ̇. Not in theta() (the reading does not use it). A sensor delay or
  // filter of total lag δ enters the fit here too, as −δ·∂i/∂λ (docs/results/identification.md).
  double theta10() const { return theta10_; }
  // Half the range of those θ10 estimates, S (0 before three): the consistency verdict's allowance.
  double theta10_spread() const;

 private:
  ReadingModelOptions options_;
  Theta theta_;
  double x3_bal_open_;  // nominal open balance flux, Wb
  double nominal5_, nominal6_;
  std::deque<std::array<double, 5>> estimates_;  // θ8, θ5, θ6, V_d, θ10 of the last operations
  double drop_ = 0.0;
  double theta10_ = 0.0;
  double last_ = 0.0;
  double residual_rms_ = std::numeric_limits<double>::infinity();
  double sigma_ = 0.0;
  mutable std::vector<double> u_coil_;  // read()'s command less the drop (kept: no allocation per reading)
};

}  // namespace r2r
