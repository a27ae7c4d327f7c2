#include "current_fit.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include <ceres/ceres.h>

#include "model_jacobian.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r::plugins {

namespace {

// The model plant stops at t_f: the pull-in phase lies outside the measured window and would only cost time.
PullIn no_pull_in() {
  PullIn p;
  p.max_duration = 0.0;
  return p;
}

SimOptions model_options(int substeps) {
  SimOptions o;
  o.integrator = Integrator::fast;
  o.substeps = substeps;
  o.sensor = SensorOptions{};  // noise-free, no ADC: the model's current is the plant's true current
  return o;
}

// One residual block: e_k = i_model,k(x) − i_k for the N samples of one operation, in A.
class OperationResidual {
 public:
  OperationResidual(const FitModel* model, const FitData* data, int substeps)
      : model_(model), data_(data), substeps_(substeps) {}

  // Ceres calls this with the current x (and with x ± h for the differences). Returning false marks x as
  // outside the model's domain (not a physical device, or a non-finite current): Ceres then rejects the step.
  bool operator()(double const* const* parameters, double* residuals) const {
    const std::vector<double> x(parameters[0], parameters[0] + model_->free.size());
    if (!model_current(*model_, x, *data_, substeps_, &current_)) return false;
    for (std::size_t k = 0; k < current_.size(); ++k) residuals[k] = current_[k] - data_->i[k];
    return true;
  }

 private:
  const FitModel* model_;
  const FitData* data_;
  int substeps_;
  mutable std::vector<double> current_;  // scratch; Ceres evaluates one block at a time (num_threads = 1)
};

// The same residual block with the Jacobian of one dual-number integration (model_jacobian.hpp): the residuals
// are the simulator's (model_current), the derivatives those of the same model integrated in ceres::Jet.
class TangentOperationResidual final : public ceres::CostFunction {
 public:
  TangentOperationResidual(const FitModel* model, const FitData* data, int substeps, int samples)
      : model_(model), data_(data), substeps_(substeps), samples_(samples) {
    set_num_residuals(samples);
    mutable_parameter_block_sizes()->push_back(static_cast<std::int32_t>(model->free.size()));
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const std::vector<double> x(parameters[0], parameters[0] + model_->free.size());
    // Levenberg–Marquardt asks for the residual of a trial point, and once the step is accepted for the residual
    // and Jacobian of the same point: the simulation is not repeated.
    if (x != current_x_ || current_.empty()) {
      current_x_.clear();
      if (!model_current(*model_, x, *data_, substeps_, &current_)) return false;
      current_x_ = x;
    }
    if (static_cast<int>(current_.size()) != samples_) return false;
    for (std::size_t k = 0; k < current_.size(); ++k) residuals[k] = current_[k] - data_->i[k];
    if (jacobians != nullptr && jacobians[0] != nullptr)
      return model_jacobian(*model_, x, *data_, samples_, substeps_, jacobians[0]);
    return true;
  }

 private:
  const FitModel* model_;
  const FitData* data_;
  int substeps_;
  int samples_;
  // The last simulated point and its current (Ceres evaluates one block at a time: num_threads = 1).
  mutable std::vector<double> current_x_, current_;
};

// Ends a solve once the model reproduces the data to rounding: at that floor the relative cost change is noise,
// so Ceres' relative tolerances would keep polishing 1e-29 into 1e-30 for several iterations.
class StopWhenExact : public ceres::IterationCallback {
 public:
  explicit StopWhenExact(double cost_floor) : cost_floor_(cost_floor) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    return s.cost <= cost_floor_ ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
  }

 private:
  double cost_floor_;
};

ceres::LossFunction* make_loss(const FitSettings& s) {
  switch (s.loss) {
    case FitLoss::huber: return new ceres::HuberLoss(s.loss_scale);
    case FitLoss::cauchy: return new ceres::CauchyLoss(s.loss_scale);
    case FitLoss::none: break;
  }
  return nullptr;
}

}  // namespace

double relative_residual(const FitModel& model, const std::vector<FitData>& window, const std::vector<double>& x,
                         int substeps) {
  double e2 = 0.0, i2 = 0.0;
  std::vector<double> current;
  for (const FitData& d : window) {
    if (!model_current(model, x, d, substeps, &current)) return std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < current.size(); ++k) {
      e2 += (current[k] - d.i[k]) * (current[k] - d.i[k]);
      i2 += d.i[k] * d.i[k];
    }
  }
  const double r = i2 > 0.0 ? std::sqrt(e2 / i2) : std::numeric_limits<double>::infinity();
  return std::isfinite(r) ? r : std::numeric_limits<double>::infinity();
}

Theta theta_of_fit(const FitModel& model, const std::vector<double>& x, double R) {
  Theta th = model.theta_nominal;
  for (std::size_t k = 0; k < model.free.size(); ++k) th(model.free[k]) = model.scale(model.free[k]) * x[k];
  th(7) = R;
  return th;
}

bool model_current(const FitModel& model, const std::vector<double>& x, const FitData& data, int substeps,
                   std::vector<double>* i_out) {
  for (double v : x)
    if (!std::isfinite(v)) return false;
  const Theta theta = theta_of_fit(model, x, data.R);
  const Rho rho = rho_of(theta, model.z_min, model.z_max);
  if (!rho.validate().empty()) return false;  // e.g. θ8 ≤ θ9 (no positive k_g), or z_s inside the stroke
  SimOptions options = model_options(substeps);
  // The extended model's eddy loop (§11): ε = R/R_e = θ10·R̂. θ10 = 0 is the model of §3 (the plain plant).
  // The central difference at the bound θ10 = 0 evaluates a small negative ε: the loop's equations continue
  // smoothly through 0 (λ̇ = (u − R i_m)/(1 + ε)), so the model answers there instead of failing the whole
  // Jacobian (which left the fit at its start whenever θ10 began on its bound); the bounds keep ε ≥ 0.
  options.effects.dynamics.eddy_epsilon = theta(Theta::kEddy) * data.R;
  if (!(options.effects.dynamics.eddy_epsilon > -0.5)) return false;
  SimulatedRelay plant(rho, model.timeline, no_pull_in(), options);
  Capture capture;
  if (!plant.execute(data.u, 1, &capture).ok) return false;
  const std::vector<double>& i = plant.trace().i;
  for (double v : i)
    if (!std::isfinite(v)) return false;
  i_out->assign(i.begin(), i.end());
  if (model.sensor)
    model.sensor->sense(*i_out, true, current_jumps(data, theta(Theta::kEddy), static_cast<int>(i.size())));
  return true;
}

std::vector<double> current_jumps(const FitData& data, double theta10, int samples, bool d_theta10) {
  if (theta10 == 0.0) return {};
  const double one_plus_eps = 1.0 + theta10 * data.R;
  const double factor = d_theta10 ? 1.0 / (one_plus_eps * one_plus_eps) : theta10 / one_plus_eps;
  std::vector<double> jumps(static_cast<std::size_t>(samples));
  for (std::size_t k = 0; k < jumps.size() && k < data.u.size(); ++k)
    jumps[k] = factor * (data.u[k] - (k > 0 ? data.u[k - 1] : 0.0));
  return jumps;
}

namespace {

// One Levenberg–Marquardt solve over the first `horizon` samples of every operation of the window, from *x.
// `seconds`: the time left for this solve (Ceres stops at its next iteration past it); at most `iterations`
// iterations.
ceres::Solver::Summary solve_stage(const FitModel& model, const FitSettings& settings,
                                   const std::vector<FitData>& window, int horizon, double seconds, int iterations,
                                   std::vector<double>* x) {
  const std::size_t n = model.free.size();
  FitModel staged = model;
  staged.timeline.t_f = horizon / model.timeline.f_s;  // the model plant simulates `horizon` samples
  std::vector<FitData> data(window.size());
  for (std::size_t w = 0; w < window.size(); ++w) {
    data[w].u.assign(window[w].u.begin(), window[w].u.begin() + horizon);
    data[w].i.assign(window[w].i.begin(), window[w].i.begin() + horizon);
    data[w].R = window[w].R;
  }

  ceres::NumericDiffOptions diff;
  diff.relative_step_size = settings.relative_step;
  ceres::Problem problem;  // owns the cost and loss functions
  for (const FitData& d : data) {
    if (settings.jacobian == FitJacobian::tangent) {
      problem.AddResidualBlock(new TangentOperationResidual(&staged, &d, settings.substeps, horizon),
                               make_loss(settings), x->data());
      continue;
    }
    auto* cost = new ceres::DynamicNumericDiffCostFunction<OperationResidual, ceres::CENTRAL>(
        new OperationResidual(&staged, &d, settings.substeps), ceres::TAKE_OWNERSHIP, diff);
    cost->AddParameterBlock(static_cast<int>(n));
    cost->SetNumResiduals(horizon);
    problem.AddResidualBlock(cost, make_loss(settings), x->data());
  }
  for (std::size_t k = 0; k < n; ++k) {
    problem.SetParameterLowerBound(x->data(), static_cast<int>(k), model.lower[k]);
    problem.SetParameterUpperBound(x->data(), static_cast<int>(k), model.upper[k]);
  }

  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;  // (horizon·M) × 8: small and dense
  options.max_num_iterations = iterations;
  // No projected line search on a step the bounds cut (Ceres' default for a constrained problem): each of its
  // up to 20 trial sizes costs a Jacobian, so an iteration cost 1 to 21 of them (~3 on the fits from θ_nom: half
  // the time of a fit) and an iteration count bounded nothing. Without it an iteration is at most one simulation
  // and one Jacobian, which is what iterations_per_operation counts.
  options.max_num_line_search_step_size_iterations = 0;
  options.num_threads = 1;                       // determinism, and the Monte Carlo owns the cores
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  // Converged when the cost changes by less than 1e-10 relative: under noise it is at the noise floor long before;
  // exact data end earlier through StopWhenExact.
  options.function_tolerance = 1e-10;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-12;
  options.max_solver_time_in_seconds = std::max(seconds, 0.0);
  double i2 = 0.0;
  for (const FitData& d : data)
    for (double v : d.i) i2 += v * v;
  StopWhenExact exact(0.5 * kExactResidual * kExactResidual * i2);  // Ceres' cost is ½ Σ e²
  options.callbacks.push_back(&exact);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return summary;
}

enum class Advance { finished, suspended, failed };

// Runs the stages of *p from where it stands on `window`, until the last ends, the budget or the deadline ends
// the fit (suspended), or a solve fails; counts into r->iterations, sets r->converged when the last stage ends.
Advance advance(const FitModel& model, const FitSettings& settings, const std::vector<FitData>& window,
                const FitLimits& limits, FitProgress* p, FitResult* r) {
  using Clock = FitLimits::Clock;
  const Timeline& tl = model.timeline;
  const int samples = static_cast<int>(window.front().i.size());
  const bool limited = limits.deadline != Clock::time_point::max();
  const std::string of = " of " + std::to_string(p->stages);
  while (p->stage <= p->stages) {
    if (p->stage_iterations >= settings.max_iterations) {  // this stage's iterations are spent: the next horizon
      r->converged = false;
      ++p->stage;
      p->stage_iterations = 0;
      continue;
    }
    const double seconds = limited ? std::chrono::duration<double>(limits.deadline - Clock::now()).count() : 1e9;
    if (seconds <= 0.0) {
      r->timed_out = true;
      r->message = "time limit in stage " + std::to_string(p->stage) + of;
      return Advance::suspended;
    }
    const int left = limits.iterations > 0 ? limits.iterations - r->iterations : std::numeric_limits<int>::max();
    if (left < 2) {  // a solve's first linearisation and one step
      r->message = "iteration budget spent in stage " + std::to_string(p->stage) + of;
      return Advance::suspended;
    }
    const double t_h = tl.t_p + (tl.t_f - tl.t_p) * p->stage / p->stages;
    const int horizon = p->stage == p->stages
                            ? samples
                            : std::clamp(static_cast<int>(std::lround(t_h * tl.f_s)), 2, samples);
    const int allowed = std::min(settings.max_iterations - p->stage_iterations, left - 1);
    const ceres::Solver::Summary summary = solve_stage(model, settings, window, horizon, seconds, allowed, &p->x);
    const int steps = std::max(static_cast<int>(summary.iterations.size()) - 1, 0);
    r->iterations += steps + 1;
    p->stage_iterations += steps;
    r->message = summary.BriefReport();
    // NO_CONVERGENCE (iteration budget spent, or the time) still returns the best point found; FAILURE means the
    // start was outside the model's domain or the evaluation failed there.
    if (summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE) {
      r->message = "stage " + std::to_string(p->stage) + ": " + r->message;
      return Advance::failed;
    }
    const bool converged =
        summary.termination_type == ceres::CONVERGENCE || summary.termination_type == ceres::USER_SUCCESS;
    if (!converged && p->stage_iterations < settings.max_iterations) {
      // Ended by this call's budget or by the time, not by the stage's own iterations: resumed later.
      r->timed_out = steps < allowed;
      r->message = std::string(r->timed_out ? "time limit" : "iteration budget spent") + " in stage " +
                   std::to_string(p->stage) + of + ": " + r->message;
      return Advance::suspended;
    }
    r->converged = converged;
    ++p->stage;
    p->stage_iterations = 0;
  }
  return Advance::finished;
}

// The fit's answer once `advance` returned: x is the better on the whole window of the fit's point and
// `fallback` (relative residual `fallback_residual`); a suspended fit keeps its own point in r->progress.
FitResult conclude(const FitModel& model, const FitSettings& settings, const std::vector<FitData>& window,
                   const FitProgress& p, Advance a, const std::vector<double>& fallback, double fallback_residual,
                   FitResult r) {
  r.x = fallback;
  if (a == Advance::failed) return r;
  for (double v : p.x)
    if (!std::isfinite(v)) {  // never hand back a non-finite point: the fallback is the best one known
      r.message = "the solver returned a non-finite point";
      return r;
    }
  r.refitted = r.iterations > 0;
  r.suspended = a == Advance::suspended;
  if (r.suspended) {
    r.converged = false;
    r.progress = p;
  } else {
    r.timed_out = false;
  }
  r.relative_residual = relative_residual(model, window, p.x, settings.substeps);
  // A fit cut short (the time, the budget, or a partial horizon) may be worse on the whole window than its
  // fallback: the better of the two is the fit.
  if (r.relative_residual <= fallback_residual) {
    r.x = p.x;
  } else {
    r.relative_residual = fallback_residual;
  }
  r.ok = std::isfinite(r.relative_residual);
  return r;
}

std::vector<double> clamped(const FitModel& model, std::vector<double> x) {
  for (std::size_t k = 0; k < x.size() && k < model.lower.size(); ++k)
    x[k] = std::clamp(x[k], model.lower[k], model.upper[k]);
  return x;
}

}  // namespace

FitResult fit_current(const FitModel& model, const FitSettings& settings, const std::vector<FitData>& window,
                      const std::vector<double>& start, double near_residual, const FitLimits& limits) {
  FitResult result;
  result.x = clamped(model, start);
  const std::vector<double> clamped_start = result.x;
  if (window.empty()) {
    result.message = "no data";
    return result;
  }
  // A start that already explains the data (the previous fit, once identified) is in the right basin: the
  // continuation would only repeat the last stage's answer at four times the cost.
  const double start_residual = relative_residual(model, window, result.x, settings.substeps);
  if (start_residual <= std::max(kExactResidual, limits.keep_residual)) {  // nothing left to fit
    result.ok = true;
    result.converged = true;
    result.relative_residual = start_residual;
    result.message = start_residual <= kExactResidual ? "the start reproduces the data"
                                                      : "the start explains the data as well as the last fit";
    return result;
  }
  const bool near = start_residual <= std::max(settings.near_residual, near_residual);
  FitProgress p;
  p.x = clamped_start;
  p.stages = settings.stages;
  p.stage = near ? settings.stages : 1;
  const Advance a = advance(model, settings, window, limits, &p, &result);
  return conclude(model, settings, window, p, a, clamped_start, start_residual, std::move(result));
}

FitResult resume_fit(const FitModel& model, const FitSettings& settings, const std::vector<FitData>& window,
                     const FitProgress& progress, const std::vector<double>& fallback, const FitLimits& limits) {
  FitResult result;
  result.x = clamped(model, fallback);
  if (window.empty() || progress.x.size() != model.free.size() || progress.stages < 1 || progress.stage < 1) {
    result.message = window.empty() ? "no data" : "no fit under way";
    return result;
  }
  const std::vector<double> kept = result.x;
  const double kept_residual = relative_residual(model, window, kept, settings.substeps);
  FitProgress p = progress;
  p.x = clamped(model, p.x);
  const Advance a = advance(model, settings, window, limits, &p, &result);
  return conclude(model, settings, window, p, a, kept, kept_residual, std::move(result));
}

}  // namespace r2r::plugins
