#include "twin_proposal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <ceres/ceres.h>

#include "../common/online_nelder_mead.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r::plugins {

namespace {

// r_k(x) = i_twin,k − ŷ2,k for the profile of θ̂(x). False outside the inversion's domain (infeasible θ̂).
class TwinResidual {
 public:
  explicit TwinResidual(const TwinProblem* p)
      : p_(p), controller_(p->timeline, p->supply), twin_(twin_rho(*p), p->timeline, no_pull_in(), twin_options(*p)) {
    profile_.resize(p->timeline.samples());
  }

  bool operator()(double const* const* parameters, double* residuals) const {
    const Theta theta = theta_of(parameters[0]);
    if (!controller_.compute(theta, &profile_).ok()) return false;
    Capture capture;
    if (!twin_.execute(profile_.u, 1, &capture).ok) return false;
    const std::vector<double>& i = twin_.trace().i;
    for (std::size_t k = 0; k < i.size(); ++k) {
      residuals[k] = i[k] - profile_.y2_hat[k];
      if (!std::isfinite(residuals[k])) return false;
    }
    return true;
  }

  Theta theta_of(const double* x) const {
    Theta th = p_->theta_nominal;
    for (std::size_t k = 0; k < p_->adapted.size(); ++k) th(p_->adapted[k]) = p_->scale(p_->adapted[k]) * x[k];
    th(7) = p_->device(7);
    return th;
  }

 private:
  static Rho twin_rho(const TwinProblem& p) { return rho_of(p.device, p.z_min, p.z_max); }
  // The identified device's eddy loop (§11 extended model), ε = θ10·R; none when θ10 = 0 (the plant of §2).
  static SimOptions twin_options(const TwinProblem& p) {
    SimOptions o;
    o.effects.dynamics.eddy_epsilon = p.device(Theta::kEddy) * p.device(7);
    return o;
  }
  static PullIn no_pull_in() {
    PullIn pull_in;
    pull_in.max_duration = 0.0;  // outside J's window
    return pull_in;
  }

  const TwinProblem* p_;
  FlatController controller_;
  mutable SimulatedRelay twin_;   // scratch state only: every execute starts from rest (one thread)
  mutable Profile profile_;
};

}  // namespace

TwinResult minimise_on_twin(const TwinProblem& p, const FitSettings& settings, const std::vector<double>& start,
                            int evaluations) {
  const std::size_t n = p.adapted.size();
  TwinResult result;
  result.x = start;
  for (std::size_t k = 0; k < n; ++k) result.x[k] = std::clamp(result.x[k], p.lower[k], p.upper[k]);
  const std::vector<double> clamped = result.x;
  if (!p.timeline.validate().empty() || !p.supply.validate().empty() || !rho_of(p.device, p.z_min, p.z_max).validate().empty())
    return result;
  {  // an infeasible start would make Ceres fail (and log): nothing to minimise from there
    const TwinResidual at_start(&p);
    std::vector<double> r(static_cast<std::size_t>(p.timeline.samples()));
    const double* x = result.x.data();
    if (!at_start(&x, r.data())) return result;
  }

  // The twin's J has the local minima of the device's (it is the same function): a derivative-free global-ish
  // phase first, the online Nelder–Mead of §7 run offline on the twin (what R2R-IM does on the device, at 0.1 ms
  // per evaluation instead of one operation), then Levenberg–Marquardt from its best point.
  if (evaluations > 0) {
    const TwinResidual twin(&p);
    std::vector<double> r(static_cast<std::size_t>(p.timeline.samples()));
    OnlineNelderMead nm(result.x, 0.05);
    for (int e = 0; e < evaluations; ++e) {
      const std::vector<double>& x = nm.ask();
      bool inside = true;
      for (std::size_t k = 0; k < n; ++k) inside = inside && x[k] >= p.lower[k] && x[k] <= p.upper[k];
      const double* px = x.data();
      double J = std::numeric_limits<double>::infinity();
      if (inside && twin(&px, r.data())) {
        J = 0.0;
        for (double v : r) J += v * v;
      }
      nm.tell(J);
    }
    result.x = nm.best();
  }

  ceres::NumericDiffOptions diff;
  diff.relative_step_size = settings.relative_step;
  ceres::Problem problem;
  auto* cost = new ceres::DynamicNumericDiffCostFunction<TwinResidual, ceres::CENTRAL>(new TwinResidual(&p),
                                                                                       ceres::TAKE_OWNERSHIP, diff);
  cost->AddParameterBlock(static_cast<int>(n));
  cost->SetNumResiduals(p.timeline.samples());
  problem.AddResidualBlock(cost, nullptr, result.x.data());
  for (std::size_t k = 0; k < n; ++k) {
    problem.SetParameterLowerBound(result.x.data(), static_cast<int>(k), p.lower[k]);
    problem.SetParameterUpperBound(result.x.data(), static_cast<int>(k), p.upper[k]);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = settings.max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  options.function_tolerance = 1e-10;
  options.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE) {
    result.x = clamped;
    return result;
  }
  result.ok = true;
  result.J = 2.0 * summary.final_cost / p.timeline.f_s;  // Ceres' cost is ½ Σ r²; J = Σ r² / f_s
  return result;
}

}  // namespace r2r::plugins
