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
  return true;
}

namespace {

// One Levenberg–Marquardt solve over the first `horizon` samples of every operation of the window, from *x.
// `seconds`: the time left for this solve (Ceres stops at its next iteration past it).
ceres::Solver::Summary solve_stage(const FitModel& model, const FitSettings& settings,
                                   const std::vector<FitData>& window, int horizon, double seconds,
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
  options.max_num_iterations = settings.max_iterations;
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

}  // namespace

FitResult fit_current(const FitModel& model, const FitSettings& settings, const std::vector<FitData>& window,
                      const std::vector<double>& start, double near_residual, const FitLimits& limits) {
  using Clock = FitLimits::Clock;
  const std::size_t n = model.free.size();
  FitResult result;
  result.x = start;
  for (std::size_t k = 0; k < n; ++k) result.x[k] = std::clamp(result.x[k], model.lower[k], model.upper[k]);
  const std::vector<double> clamped_start = result.x;
  if (window.empty()) {
    result.message = "no data";
    return result;
  }

  const Timeline& tl = model.timeline;
  const int samples = static_cast<int>(window.front().i.size());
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
  const bool limited = limits.deadline != Clock::time_point::max();
  bool solved = false;
  for (int s = near ? settings.stages : 1; s <= settings.stages; ++s) {
    const double seconds = limited ? std::chrono::duration<double>(limits.deadline - Clock::now()).count() : 1e9;
    if (seconds <= 0.0) {
      result.timed_out = true;
      result.message = "time limit before stage " + std::to_string(s) + " of " + std::to_string(settings.stages);
      break;
    }
    const double t_h = tl.t_p + (tl.t_f - tl.t_p) * s / settings.stages;
    const int horizon = s == settings.stages ? samples : std::clamp(static_cast<int>(std::lround(t_h * tl.f_s)), 2, samples);
    const ceres::Solver::Summary summary = solve_stage(model, settings, window, horizon, seconds, &result.x);
    solved = true;
      result.iterations += static_cast<int>(summary.iterations.size());
    result.message = summary.BriefReport();
    // NO_CONVERGENCE (iteration budget spent, or the time) still returns the best point found; FAILURE means the
    // start was outside the model's domain or the evaluation failed there.
    if (summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE) {
      result.x = clamped_start;
      result.message = "stage " + std::to_string(s) + ": " + result.message;
      return result;
    }
    if (limited && Clock::now() >= limits.deadline) {
      result.timed_out = s < settings.stages || summary.termination_type == ceres::NO_CONVERGENCE;
      if (result.timed_out) {
        result.message = "time limit in stage " + std::to_string(s) + " of " + std::to_string(settings.stages) +
                         ": " + result.message;
        break;
      }
    }
    result.converged = summary.termination_type == ceres::CONVERGENCE ||
                       summary.termination_type == ceres::USER_SUCCESS;
  }
  if (result.timed_out) result.converged = false;
  for (double v : result.x)
    if (!std::isfinite(v)) {  // never hand back a non-finite point: the start is the best one known
      result.x = clamped_start;
      result.message = "the solver returned a non-finite point";
      return result;
    }
  result.refitted = solved;
  result.relative_residual = relative_residual(model, window, result.x, settings.substeps);
  // A fit cut short (the time, or a partial horizon) may be worse on the whole window than where it began: the
  // better of the two is the fit.
  if (!(result.relative_residual <= start_residual)) {
    result.x = clamped_start;
    result.relative_residual = start_residual;
  }
  result.ok = std::isfinite(result.relative_residual);
  return result;
}

}  // namespace r2r::plugins
