#include "r2r/adapt/strategy_problem.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace r2r {

std::vector<int> StrategyProblem::adapted_or_default() const {
  return adapted.empty() ? default_adapted(mapping) : adapted;
}

std::vector<double> StrategyProblem::lower_or_default() const {
  return lower.empty() ? std::vector<double>(adapted_or_default().size(), defaults::kBoundLower) : lower;
}

std::vector<double> StrategyProblem::upper_or_default() const {
  return upper.empty() ? std::vector<double>(adapted_or_default().size(), defaults::kBoundUpper) : upper;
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
      problem(name + ": not a θ index 1..9");
      continue;
    }
    if (j == 7) problem(name + ": θ7 (R) is measured (R̂), not adapted");
    if (std::count(a.begin(), a.end(), j) > 1) problem(name + ": listed more than once");
    const double nom = theta_nominal(j);
    if (!std::isfinite(nom) || nom == 0.0)
      problem(name + ": θ_nom," + std::to_string(j) + " = " + std::to_string(nom) +
              " cannot scale x = θ̂/θ_nom (must be finite and nonzero)");
  }
  if (lo.size() != a.size() || hi.size() != a.size()) {
    problem("bounds: " + std::to_string(lo.size()) + " lower and " + std::to_string(hi.size()) +
            " upper bounds for " + std::to_string(a.size()) + " adapted components");
  } else {
    for (std::size_t k = 0; k < a.size(); ++k)
      if (!(std::isfinite(lo[k]) && std::isfinite(hi[k]) && lo[k] <= 1.0 && 1.0 <= hi[k] && lo[k] < hi[k]))
        problem("bounds of θ" + std::to_string(a[k]) + ": [" + std::to_string(lo[k]) + ", " +
                std::to_string(hi[k]) + "] must be finite and contain x = 1 (operation 1 uses θ_nom)");
  }
  for (int j = 1; j <= Theta::kSize; ++j)
    if (!std::isfinite(theta_nominal(j))) problem("theta_nominal(" + std::to_string(j) + ") is not finite");
  if (!(std::isfinite(initial_step) && initial_step > 0.0))
    problem("initial_step = " + std::to_string(initial_step) + " must be a positive number");
  return out;
}

bool StrategyProblem::in_bounds(const Theta& theta_hat, int* first_violation) const {
  // Called once or twice per operation: read the defaults in place rather than through the copying getters.
  static const std::vector<int> paper_default = default_adapted(Mapping::paper);
  static const std::vector<int> stops_default = default_adapted(Mapping::stops);
  const std::vector<int>& a = !adapted.empty() ? adapted : mapping == Mapping::stops ? stops_default : paper_default;
  for (std::size_t k = 0; k < a.size() && (lower.empty() || k < lower.size()) && (upper.empty() || k < upper.size());
       ++k) {
    const double lo = lower.empty() ? defaults::kBoundLower : lower[k];
    const double hi = upper.empty() ? defaults::kBoundUpper : upper[k];
    const double x = theta_hat(a[k]) / theta_nominal(a[k]);
    if (!(x >= lo && x <= hi)) {  // written so that NaN is outside
      if (first_violation != nullptr) *first_violation = a[k];
      return false;
    }
  }
  return true;
}

}  // namespace r2r
