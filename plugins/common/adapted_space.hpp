// The space the strategies search (case study §7): x_j = θ̂_j / θ_nom,j for the adapted components, with
// bounds; every other component of θ̂ is asked at its nominal value (θ7 too: the host replaces it by R̂).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "r2r/sdk/strategy.hpp"
#include "state_codec.hpp"

namespace r2r::plugins {

class AdaptedSpace {
 public:
  // Throws sdk::Error(R2R_ERR_INVALID_ARGUMENT) naming what is inconsistent in the problem.
  AdaptedSpace(const sdk::Problem& p, const std::string& strategy_id) : problem_(p) {
    const auto bad = [&](const std::string& what) {
      throw sdk::Error(R2R_ERR_INVALID_ARGUMENT, "strategy '" + strategy_id + "': " + what);
    };
    const std::size_t n = p.adapted.size();
    if (n == 0) bad("no adapted component");
    if (p.lower.size() != n || p.upper.size() != n) bad("one lower and one upper bound per adapted component");
    for (std::size_t k = 0; k < n; ++k) {
      const int j = p.adapted[k];
      if (j < 1 || j > static_cast<int>(sdk::kThetaSize)) bad("adapted index " + std::to_string(j) + " not in 1..9");
      if (j == 7) bad("θ7 (R) is measured (R̂), not adapted");
      if (std::count(p.adapted.begin(), p.adapted.end(), j) > 1) bad("θ" + std::to_string(j) + " adapted twice");
      const double nom = p.theta_nominal[static_cast<std::size_t>(j - 1)];
      if (!std::isfinite(nom) || nom == 0.0) bad("θ_nom," + std::to_string(j) + " must be finite and nonzero");
      if (!(std::isfinite(p.lower[k]) && std::isfinite(p.upper[k]) && p.lower[k] < p.upper[k] &&
            p.lower[k] <= 1.0 && 1.0 <= p.upper[k]))
        bad("bounds of θ" + std::to_string(j) + " must be finite, ordered, and contain x = 1");
    }
    for (double v : p.theta_nominal)
      if (!std::isfinite(v)) bad("θ_nom must be finite");
    if (!(std::isfinite(p.initial_step) && p.initial_step > 0.0)) bad("initial_step must be positive");
  }

  std::size_t dimension() const { return problem_.adapted.size(); }
  const sdk::Problem& problem() const { return problem_; }
  double lower(std::size_t k) const { return problem_.lower[k]; }
  double upper(std::size_t k) const { return problem_.upper[k]; }

  // θ̂ of a point x: nominal everywhere, θ_nom,j·x_k for the adapted components.
  void to_theta(const std::vector<double>& x, sdk::ThetaOut theta) const {
    std::copy(problem_.theta_nominal.begin(), problem_.theta_nominal.end(), theta.begin());
    for (std::size_t k = 0; k < x.size(); ++k) {
      const auto j = static_cast<std::size_t>(problem_.adapted[k] - 1);
      theta[j] = problem_.theta_nominal[j] * x[k];
    }
  }

  // Whether the adapted components of theta equal those to_theta(x) produces, bitwise.
  bool same_point(const std::vector<double>& x, sdk::ThetaIn theta) const {
    double expected[sdk::kThetaSize];
    to_theta(x, sdk::ThetaOut(expected, sdk::kThetaSize));
    for (int j : problem_.adapted)
      if (theta[static_cast<std::size_t>(j - 1)] != expected[j - 1]) return false;
    return true;
  }

  bool in_bounds(const std::vector<double>& x) const {
    for (std::size_t k = 0; k < x.size(); ++k)
      if (!(x[k] >= problem_.lower[k] && x[k] <= problem_.upper[k])) return false;
    return true;
  }

  std::vector<double> clamp(std::vector<double> x) const {
    for (std::size_t k = 0; k < x.size(); ++k) x[k] = std::clamp(x[k], problem_.lower[k], problem_.upper[k]);
    return x;
  }

  std::vector<double> ones() const { return std::vector<double>(dimension(), 1.0); }

  // What a saved state depends on besides the strategy's options (geometry does not matter to these strategies).
  Fnv1a fingerprint() const {
    Fnv1a h;
    h.integer(problem_.mapping);
    for (double v : problem_.theta_nominal) h.number(v);
    for (std::size_t k = 0; k < dimension(); ++k)
      h.integer(problem_.adapted[k]).number(problem_.lower[k]).number(problem_.upper[k]);
    h.number(problem_.initial_step).integer(static_cast<std::int64_t>(problem_.seed));
    return h;
  }

 private:
  sdk::Problem problem_;
};

}  // namespace r2r::plugins
