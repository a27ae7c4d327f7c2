// Model adequacy (case study §11 "Model adequacy"): is the converged J at the noise floor, or is the model class
// missing the plant? Shared by the daemon's `model_inadequate` condition and the Monte Carlo's alarm rates.
//
// At convergence J = Σ_k (i_k − ŷ2,k)²/f_s should fall to J_noise = (σ² + Δ²/12)·N/f_s (σ the current noise, Δ the
// ADC step, N samples). The monitor compares the *lowest* J of the last `window` operations with J_noise: the best
// point as the adaptation keeps re-measuring it, which exploration never lowers, so a strategy still searching
// does not look inadequate by its exploring asks. When that stays above factor·J_noise after `warmup` operations,
// and is no longer falling (by converging_factor over a window: else the adaptation has not converged yet), the
// condition is raised (once; cleared when it falls below half the threshold again), with the ratio and the
// residual's strongest structure: its correlation with regressors that point at a cause (the flux rate u − R̂ î,
// which an eddy loop adds to the current; the predicted current itself, a gain error; a constant, an offset; the
// current's rate, a delay or filter), or, when the model's own directions ∂ŷ2/∂θ̂ explain more of it, "theta":
// a change of θ̂ would lower J, so the strategy has not converged (or a θ it does not adapt is off). At a
// converged compromise the residual is orthogonal to those directions, so a cause outside the model shows.
//
// σ: the configured sensor noise when there is one; otherwise estimated from the pre-flux samples, where the
// current of a held-open armature follows the smooth flux build-up s(t/t_p) exactly: the second difference
// leaves 6σ² of white noise and of the smooth part a few µA at 100 kHz (adding ~1e-4 to σ² at σ = 0.5 mA). With neither
// noise nor ADC the floor is the integrator's own (defaults::kNumericalFloor*, measured, docs/strategies.md).
// An estimate comes from the driver's own samples, so it is bounded: it is used within [sigma_min, sigma_max], and
// one outside them, or `sigma_jump` times away from the estimate at the end of the warm-up (the reference), raises
// a warning of its own (`sigma_suspect`). While the condition is raised it is judged with the lower of σ now and σ
// at its raising: a σ that grows (a driver adding noise to its pre-flux samples) never clears it; only a lower J does.
// The extended model (θ10 ≠ 0) adds the hold floor: the current predicts the continuous flux rate at t_k, but the
// coil sampled at t_k⁺ carries the eddy share θ10·ẋ3 of the held voltage u_k = u_ff(t_k + T/2) (hold_floor()).
// A non-finite J, σ or residual is never counted: no alarm is ever raised on NaN.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace r2r {

struct AdequacyOptions {
  double factor = 10.0;      // k: inadequate when the window's lowest J exceeds k·J_noise, > 1
  int window = 50;           // operations whose lowest J is compared
  int warmup = 100;          // operations before the condition may be raised (the adaptation converges first)
  // "Not converged" is not "inadequate": while the window's lowest J is still falling by more than this factor
  // over the last `window` operations, a J above the threshold is the adaptation on its way (reported as
  // converging), not a model that cannot follow the plant, > 1.
  double converging_factor = 2.0;
  double sigma = std::numeric_limits<double>::quiet_NaN();  // configured white current noise, A (NaN: estimate)
  double adc_step = 0.0;     // quantisation step of the current's ADC, A (0: none)
  double numerical_floor = 1e-12;  // A²·s: J_noise's lower bound (the integrator's converged in-class J)
  //                                  (plus hold_floor() under the extended model)
  double sigma_min = 0.0;    // A: an estimated σ is used no lower than this (a warning below it)
  double sigma_max = 0.01;   // A: ... and no higher than this (a warning above it); +inf: no ceiling
  double sigma_jump = 2.0;   // an estimate this factor above or below the reference raises the warning, > 1
  // The consistency verdict (`theta_inconsistent`, consistency.hpp): the played θ̂'s held-open part against the
  // reading model identified from the held-open samples. Off by default (measured: docs/strategies.md).
  bool consistency = false;
  double consistency_tolerance = 0.1;   // relative deviation allowed beyond the reading model's spread, > 0
  double consistency_theta10 = 1e-3;    // S: θ̂10's absolute deviation allowed beyond its spread, > 0
  // "" when usable; else one "key: message" per line (keys "factor", "window", "warmup", ...).
  std::string validate() const;
};

// J_noise = (σ² + Δ²/12)·N/f_s, A²·s; NaN for a non-finite or negative σ.
double noise_floor(double sigma, double adc_step, int samples, double f_s);

// What the extended model's prediction leaves of J on a plant it describes exactly, A²·s: the sample of t_k⁺
// carries the eddy current of the voltage held over [t_k, t_k+1], u_k = u_ff(t_k + T/2), the prediction that of
// u_ff(t_k), so e_k = θ10·(u_k − u_ff(t_k))/(1 + θ10 R̂), with u_ff(t_k) ≈ (u_{k−1} + u_k)/2. Grows as θ10²
// (docs/strategies.md "Model adequacy"); 0 for θ10 = 0 (the model of §3); NaN for non-finite inputs.
double hold_floor(std::span<const double> u, double theta10, double R_hat, double f_s);

// σ of white noise on samples i[first, first + count) of a smooth signal, from their second differences
// (E[(Δ²n)²] = 6σ²); NaN when fewer than 3 samples or any is not finite.
double estimate_sigma(std::span<const double> i, int first, int count);

// The regressor the residual e = i − î correlates with most (|Pearson correlation|), over one operation; with
// `directions` (the model's ∂ŷ2/∂θ̂_j, column-major, a multiple of the samples long) also "theta", whose
// "correlation" is √ of the share of Σe² their least-squares fit explains, when that is larger.
struct ResidualStructure {
  const char* regressor = "none";  // "theta" (not converged), "flux_rate" (eddy loop), "current" (gain),
                                   // "offset", "current_rate" (delay)
  double correlation = 0.0;        // signed, in [−1, 1]; 0 when nothing could be computed
};
ResidualStructure residual_structure(std::span<const double> i, std::span<const double> y2_hat,
                                     std::span<const double> u, double R_hat,
                                     std::span<const double> directions = {});

// The model's own directions at an operation's θ̂ (∂ŷ2/∂θ̂_j, column-major), made only when the residual's
// structure is computed; empty when not known.
using ModelDirections = std::function<std::vector<double>()>;

struct AdequacyState {
  bool inadequate = false;     // the condition is raised
  bool raised = false;         // raised by the last observe() (a transition: journal it once)
  bool cleared = false;        // cleared by the last observe()
  double J_low = std::numeric_limits<double>::quiet_NaN();    // lowest J of the window, A²·s
  double J_noise = std::numeric_limits<double>::quiet_NaN();  // the floor it is compared with, A²·s
  double ratio = std::numeric_limits<double>::quiet_NaN();    // J_low / J_noise
  double sigma = std::numeric_limits<double>::quiet_NaN();    // σ used, A (configured or estimated)
  bool sigma_estimated = false;
  // J_low fell by more than converging_factor over the last `window` operations: while the ratio is above the
  // factor this is "not converged yet", and the condition is not raised on it.
  bool converging = false;
  double sigma_estimate = std::numeric_limits<double>::quiet_NaN();   // the estimate before the bounds, A
  double sigma_reference = std::numeric_limits<double>::quiet_NaN();  // the estimate when the warm-up ended, A
  double sigma_at_raise = std::numeric_limits<double>::quiet_NaN();   // σ used when the condition was raised, A
  bool sigma_suspect = false;          // the estimate is outside the bounds or far from the reference
  bool sigma_suspect_raised = false;   // set by the last observe() (a transition: journal it once)
  bool sigma_suspect_cleared = false;
  const char* sigma_reason = "";       // "above sigma_max", "below sigma_min", "jumped from the reference", ""
  ResidualStructure structure;  // while raised: of an operation at the window's lowest J
  std::int64_t since = 0;       // operation at which the condition was raised (0: not raised)
};

class AdequacyMonitor {
 public:
  AdequacyMonitor(const AdequacyOptions& options, double f_s, int preflux_samples);
  // One performed operation: its J, its samples (current, prediction, applied voltage), R̂ and the θ̂10 of its
  // profile (0 for the model of §3), and the model's directions at its θ̂ (for the residual's structure).
  // Returns the new state.
  const AdequacyState& observe(std::int64_t operation, double J, std::span<const double> i,
                               std::span<const double> y2_hat, std::span<const double> u, double R_hat,
                               double theta10, const ModelDirections& directions = {});
  const AdequacyState& state() const { return state_; }
  const AdequacyOptions& options() const { return options_; }

 private:
  struct Entry {
    std::int64_t operation;
    double J;
  };
  AdequacyOptions options_;
  double f_s_;
  int preflux_;
  std::deque<Entry> window_;
  std::deque<double> sigmas_;  // estimated σ of the window's operations (median used)
  std::deque<double> lows_;    // J_low after each of the last window + 1 fresh operations
  std::int64_t seen_ = 0;
  AdequacyState state_;
  // σ of this operation's samples: configured, else the bounded median of the window's estimates; and the
  // noise warning's transitions.
  void update_sigma(std::span<const double> i);
  void judge_sigma(int samples);
};

}  // namespace r2r
