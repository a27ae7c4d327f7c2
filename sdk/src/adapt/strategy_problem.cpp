#include "r2r/adapt/strategy_problem.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace r2r {

std::vector<int> StrategyProblem::adapted_or_default() const {
  return adapted.empty() ? default_adapted(mapping, eddy) : adapted;
}

bool StrategyProblem::adapts(int j) const {
  const std::vector<int> a = adapted_or_default();
  return std::find(a.begin(), a.end(), j) != a.end();
}

namespace {

std::vector<double> default_bounds(const std::vector<int>& adapted, double theta_bound, double theta10_bound) {
  std::vector<double> b;
  for (int j : adapted) b.push_back(j == Theta::kEddy ? theta10_bound : theta_bound);
  return b;
}

}  // namespace

std::vector<double> StrategyProblem::lower_or_default() const {
  return lower.empty() ? default_bounds(adapted_or_default(), defaults::kBoundLower, defaults::kTheta10BoundLower)
                       : lower;
}

std::vector<double> StrategyProblem::upper_or_default() const {
  return upper.empty() ? default_bounds(adapted_or_default(), defaults::kBoundUpper, defaults::kTheta10BoundUpper)
                       : upper;
}

std::string StrategyProblem::validate() const {
  std::string out;
  auto problem = [&](const std::string& s) { out += (out.empty() ? "" : "\n") + s; };
  const std::vector<int> a = adapted_or_default();
  const std::vector<double> lo = lower_or_default(), hi = upper_or_default();
  if (a.empty()) problem("adapted: no component to adapt");
  for (std::size_t k = 0; k < a.size(); ++k) {
    const int j = a[k];
    const std::string name = "adapted[" + std::to_string(k) + "] = " + std::to_string(j);
    if (j < 1 || j > Theta::kSize) {
      problem(name + ": not a θ index 1..10");
      continue;
    }
    if (j == 7) problem(name + ": θ7 (R) is measured (R̂), not adapted");
    if (std::count(a.begin(), a.end(), j) > 1) problem(name + ": listed more than once");
    if (j == Theta::kEddy) {
      if (!eddy) problem(name + ": θ10 (the eddy loop) is adapted only with the extended model (model.eddy)");
      if (!(std::isfinite(theta10_scale) && theta10_scale > 0.0))
        problem(name + ": theta10_scale = " + std::to_string(theta10_scale) + " must be positive");
      if (!(std::isfinite(theta10_step) && theta10_step > 0.0))
        problem(name + ": theta10_step = " + std::to_string(theta10_step) + " must be positive");
      continue;
    }
    const double nom = theta_nominal(j);
    if (!std::isfinite(nom) || nom == 0.0)
      problem(name + ": θ_nom," + std::to_string(j) + " = " + std::to_string(nom) +
              " cannot scale x = θ̂/θ_nom (must be finite and nonzero)");
  }
  if (lo.size() != a.size() || hi.size() != a.size()) {
    problem("bounds: " + std::to_string(lo.size()) + " lower and " + std::to_string(hi.size()) +
            " upper bounds for " + std::to_string(a.size()) + " adapted components");
  } else {
    for (std::size_t k = 0; k < a.size(); ++k) {
      // Operation 1 uses θ_nom: x = 1 for θ1..θ9, θ10,nom/theta10_scale for θ10.
      const double start = a[k] == Theta::kEddy ? theta_nominal(a[k]) / theta10_scale : 1.0;
      if (!(std::isfinite(lo[k]) && std::isfinite(hi[k]) && lo[k] <= start && start <= hi[k] && lo[k] < hi[k]))
        problem("bounds of θ" + std::to_string(a[k]) + ": [" + std::to_string(lo[k]) + ", " +
                std::to_string(hi[k]) + "] must be finite and contain the start x = " + std::to_string(start) +
                " (operation 1 uses θ_nom)");
    }
  }
  for (int j = 1; j <= Theta::kSize; ++j)
    if (!std::isfinite(theta_nominal(j))) problem("theta_nominal(" + std::to_string(j) + ") is not finite");
  if (!eddy && theta_nominal(Theta::kEddy) != 0.0)
    problem("theta_nominal(10) = " + std::to_string(theta_nominal(Theta::kEddy)) +
            " needs the extended model (eddy); θ10 = 0 is the model of §3");
  if (!(std::isfinite(initial_step) && initial_step > 0.0))
    problem("initial_step = " + std::to_string(initial_step) + " must be a positive number");
  if (const std::string s = sensor.validate(); !s.empty()) problem("sensor: " + s);
  return out;
}

bool StrategyProblem::in_bounds(const Theta& theta_hat, int* first_violation) const {
  // Called once or twice per operation: read the defaults in place rather than through the copying getters.
  static const std::vector<int> defaults_of[2][2] = {
      {default_adapted(Mapping::paper, false), default_adapted(Mapping::paper, true)},
      {default_adapted(Mapping::stops, false), default_adapted(Mapping::stops, true)}};
  const std::vector<int>& a =
      !adapted.empty() ? adapted : defaults_of[mapping == Mapping::stops ? 1 : 0][eddy ? 1 : 0];
  for (std::size_t k = 0; k < a.size() && (lower.empty() || k < lower.size()) && (upper.empty() || k < upper.size());
       ++k) {
    const bool is10 = a[k] == Theta::kEddy;
    const double lo = !lower.empty() ? lower[k] : is10 ? defaults::kTheta10BoundLower : defaults::kBoundLower;
    const double hi = !upper.empty() ? upper[k] : is10 ? defaults::kTheta10BoundUpper : defaults::kBoundUpper;
    const double x = theta_hat(a[k]) / scale(a[k]);
    if (!(x >= lo && x <= hi)) {  // written so that NaN is outside
      if (first_violation != nullptr) *first_violation = a[k];
      return false;
    }
  }
  return true;
}

}  // namespace r2r
