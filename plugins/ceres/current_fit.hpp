// The least-squares fit of the identifiable hybrid model to measured currents (the `ceres` strategy's core).
//
// The identifiable model with its stops is a physical device (rho_of(θ, z_min, z_max), docs/model.md), so the
// current the model predicts for an applied voltage u is the current of SimulatedRelay(rho_of(θ)) under u. The
// fit chooses the free components x_k = θ_{F_k}/θ_nom,{F_k} (F: the adapted components and the stop
// coordinates θ8, θ9) to minimise Σ_ops Σ_k ρ((i_sim,k(θ; u_op, R_op) − i_op,k)²) with Ceres: one residual
// block of N samples per operation in the window, derivatives from one dual-number integration of
// the model (model_jacobian.hpp; central differences on request), box bounds.
//
// Continuation in the horizon: the hybrid model's output error has spurious minima where the model lands at
// another time than the device (a long free flight lets mechanical errors compensate each other). Fitting first
// the samples up to a short horizon (pre-flux and the start of the motion, where the model is nearly linear in its
// errors), then longer ones, each stage warm-started from the last, walks into the right basin: from θ_nom,
// one operation of exact data gives θ to 1e-5 where a direct fit of all samples stops at a local minimum with
// θ1 off by 20 %.
#pragma once

#include <chrono>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "r2r/control/measurement_chain.hpp"
#include "r2r/control/timeline.hpp"
#include "r2r/model/theta.hpp"

namespace r2r::plugins {

// What one operation tells the fit: the voltage applied, the current measured and the resistance to model it
// with (R̂ measured after the hold: the coil's resistance during this operation, to sensor accuracy).
struct FitData {
  std::vector<double> u;  // V, held over [t_k, t_k+1)
  std::vector<double> i;  // A, sampled at t_k
  double R = 0.0;         // Ω
};

// A relative residual this small is rounding: the model reproduces the data exactly.
inline constexpr double kExactResidual = 1e-10;

enum class FitLoss { none, huber, cauchy };

// How the fit differentiates the model's current: one integration in dual numbers (model_jacobian.hpp), or
// central differences (2p simulations per Jacobian: the reference the tangent one is checked against).
enum class FitJacobian { tangent, central };

struct FitSettings {
  FitLoss loss = FitLoss::none;
  double loss_scale = 1e-3;         // A: residuals beyond it are down-weighted (huber, cauchy)
  FitJacobian jacobian = FitJacobian::tangent;
  double relative_step = 1e-6;      // central differences: step max(|x|·relative_step, sqrt(ε)) in x
  int max_iterations = 50;          // Levenberg–Marquardt iterations per stage
  int stages = 4;                   // horizons t_p + (t_f − t_p)·s/stages, s = 1..stages (1: all samples at once)
  double near_residual = 1e-4;      // a start whose relative residual is below this skips to the last stage
  int substeps = 1;                 // RK4 steps per sample period of the model plant
};

// The model every fit simulates: the operation geometry, θ_nom, the stops and which components are free.
struct FitModel {
  Timeline timeline;
  double z_min = 0.0, z_max = 1e-3;  // m: the known stops of the geometry (rho_of needs them)
  Theta theta_nominal;               // the value of every component that is not free (θ7: per operation R)
  Theta scale;                       // θ_j = scale_j x_j on the free components: θ_nom,j; θ10: theta10_scale
  std::vector<int> free;             // 1-based θ indices of x, sorted
  std::vector<double> lower, upper;  // bounds on x, one per free component
  // The current sensor between the coil and the samples (the problem's, ABI 1.2): the model's current is
  // compared with the data as it would read it. None: the coil current itself.
  std::optional<MeasurementChain> sensor;
};

// A fit the iteration budget (or the deadline) ended before its last stage: where its continuation stands, so
// that it can go on at the next operation, on that operation's window (resume_fit). Part of a saved state.
struct FitProgress {
  std::vector<double> x;     // the point the fit has reached (over FitModel::free)
  int stages = 1;            // horizons of this fit
  int stage = 1;             // the stage that runs next, 1..stages
  int stage_iterations = 0;  // Levenberg–Marquardt iterations that stage has spent (of max_iterations)
};

struct FitResult {
  bool ok = false;                    // the solver ran from a valid start and returned a usable point
  std::vector<double> x;              // the fitted x (the start when !ok)
  double relative_residual = 0.0;     // sqrt(Σ e² / Σ i²) over the window at x, 1
  int iterations = 0;                 // linearisations: each solve's iterations plus its first (the cost unit)
  bool converged = false;             // the last stage ended on a tolerance (not on its iteration budget or time)
  bool refitted = false;              // false: the start was kept without a solve (it explained the data)
  bool timed_out = false;             // the deadline ended the fit: x is the better of the start and the fit so far
  // The iteration budget or the deadline ended the fit before its last stage did: x is the better of the start
  // (resume_fit: the caller's fallback) and the fit so far, `progress` where the continuation stands.
  bool suspended = false;
  FitProgress progress;
  std::string message;                // Ceres' summary line, or why no fit was possible
};

// What bounds one fit besides its settings.
struct FitLimits {
  using Clock = std::chrono::steady_clock;
  // A start whose relative residual is at most this (or kExactResidual) is kept without a solve: it already
  // explains the data (the caller's converged last fit at its floor).
  double keep_residual = 0.0;
  // The solve stops here and keeps the better of its start and its best point so far.
  Clock::time_point deadline = Clock::time_point::max();
  // The most iterations the call may spend (0: no limit), counted as FitResult::iterations counts them: every
  // linearisation, the first of each solve included. A solve needs 2 to start; with fewer the fit is suspended.
  int iterations = 0;
};

// θ of a point x: nominal everywhere, θ_nom·x on the free components, θ7 = R.
Theta theta_of_fit(const FitModel& model, const std::vector<double>& x, double R);

// The noise-free current of the model at x under data.u (N samples), with data.R, as model.sensor reads it;
// false if x is not a device.
bool model_current(const FitModel& model, const std::vector<double>& x, const FitData& data, int substeps,
                   std::vector<double>* i_out);

// Where the model's current steps with the held voltage at t_k, i(t_k⁺) − i(t_k⁻) for the first `samples` samples
// (the eddy loop's θ10 Δu_k/(1 + ε), ε = θ10 R, §11.1; Δu_0 from no voltage), or with `d_theta10` its derivative
// with respect to θ10, Δu_k/(1 + ε)². What the sensor's filter needs (MeasurementChain::sense); empty when θ10
// is 0.
std::vector<double> current_jumps(const FitData& data, double theta10, int samples, bool d_theta10 = false);

// Fits x to every operation of `window`, starting from `start` (clamped into the bounds). Deterministic: the same
// inputs give the same bits (one thread, no randomness).
// `near_residual` overrides settings.near_residual when larger (the caller's noise floor: the residual its last fit
// reached).
FitResult fit_current(const FitModel& model, const FitSettings& settings, const std::vector<FitData>& window,
                      const std::vector<double>& start, double near_residual = 0.0, const FitLimits& limits = {});

// Goes on with a suspended fit on `window` (the newest data) from progress.x, within `limits` (keep_residual is
// not used: a fit under way is not kept). `fallback` (the caller's best point) is what x is when the fit is worse
// on this window. A fit still not finished is suspended again.
FitResult resume_fit(const FitModel& model, const FitSettings& settings, const std::vector<FitData>& window,
                     const FitProgress& progress, const std::vector<double>& fallback, const FitLimits& limits = {});

// The relative residual sqrt(Σ e²/Σ i²) of x over the window (+∞ when x is not a device).
double relative_residual(const FitModel& model, const std::vector<FitData>& window, const std::vector<double>& x,
                         int substeps);

}  // namespace r2r::plugins
