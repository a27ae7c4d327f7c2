// The space the strategies search (case study §7): x_j = θ̂_j / θ_nom,j for the adapted components, with
// bounds; every other component of θ̂ is asked at its nominal value (θ7 too: the host replaces it by R̂). The
// extended model's θ10 (§11) is searched in units of theta10_scale: x10 = θ̂10/theta10_scale, from
// θ10,nom/theta10_scale with its own initial step (sdk::Problem::scale, start, step).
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
      if (j < 1 || j > static_cast<int>(sdk::kThetaSize)) bad("adapted index " + std::to_string(j) + " not in 1..10");
      if (j == 7) bad("θ7 (R) is measured (R̂), not adapted");
      if (std::count(p.adapted.begin(), p.adapted.end(), j) > 1) bad("θ" + std::to_string(j) + " adapted twice");
      const double scale = p.scale(j);
      if (!std::isfinite(scale) || scale == 0.0)
        bad(j == sdk::kEddy ? std::string("theta10_scale must be finite and nonzero")
                            : "θ_nom," + std::to_string(j) + " must be finite and nonzero");
      const double x0 = p.start(j);
      if (!(std::isfinite(p.lower[k]) && std::isfinite(p.upper[k]) && p.lower[k] < p.upper[k] &&
            p.lower[k] <= x0 && x0 <= p.upper[k]))
        bad("bounds of θ" + std::to_string(j) + " must be finite, ordered, and contain the start x = " +
            std::to_string(x0));
      if (!(std::isfinite(p.step(j)) && p.step(j) > 0.0)) bad("the initial step of θ" + std::to_string(j) + " must be positive");
    }
    for (double v : p.theta_nominal)
      if (!std::isfinite(v)) bad("θ_nom must be finite");
    if (!(std::isfinite(p.initial_step) && p.initial_step > 0.0)) bad("initial_step must be positive");
  }

  std::size_t dimension() const { return problem_.adapted.size(); }
  const sdk::Problem& problem() const { return problem_; }
  double lower(std::size_t k) const { return problem_.lower[k]; }
  double upper(std::size_t k) const { return problem_.upper[k]; }

  // θ̂ of a point x: nominal everywhere, scale_j·x_k for the adapted components (θ_nom,j·x_k for θ1..θ9).
  void to_theta(const std::vector<double>& x, sdk::ThetaOut theta) const {
    std::copy(problem_.theta_nominal.begin(), problem_.theta_nominal.end(), theta.begin());
    for (std::size_t k = 0; k < x.size(); ++k) {
      const int j = problem_.adapted[k];
      theta[static_cast<std::size_t>(j - 1)] = problem_.scale(j) * x[k];
    }
  }

  // Component k's scale (θ_nom,j, or theta10_scale) and the problem's start and initial steps in x.
  double scale(std::size_t k) const { return problem_.scale(problem_.adapted[k]); }
  bool adapts_theta10() const { return problem_.adapts(sdk::kEddy); }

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

  // Operation 1's point: x = 1 for θ1..θ9, θ10,nom/theta10_scale for θ10 (ones() when θ10 is not adapted).
  std::vector<double> start() const {
    std::vector<double> x = ones();
    for (std::size_t k = 0; k < x.size(); ++k)
      if (problem_.adapted[k] == sdk::kEddy) x[k] = problem_.start(sdk::kEddy);
    return x;
  }
  // The initial simplex steps: initial_step for θ1..θ9, theta10_step for θ10.
  std::vector<double> steps() const {
    std::vector<double> s(dimension(), problem_.initial_step);
    for (std::size_t k = 0; k < s.size(); ++k)
      if (problem_.adapted[k] == sdk::kEddy) s[k] = problem_.theta10_step;
    return s;
  }

  // What a saved state depends on besides the strategy's options (geometry does not matter to these strategies).
  Fnv1a fingerprint() const {
    Fnv1a h;
    h.integer(problem_.mapping);
    for (std::size_t j = 0; j < R2R_THETA_SIZE; ++j) h.number(problem_.theta_nominal[j]);
    for (std::size_t k = 0; k < dimension(); ++k)
      h.integer(problem_.adapted[k]).number(problem_.lower[k]).number(problem_.upper[k]);
    h.number(problem_.initial_step).integer(static_cast<std::int64_t>(problem_.seed));
    // θ10 enters only when adapted: states saved before the extended model existed keep their fingerprint.
    const double theta10_nominal = problem_.theta_nominal[sdk::kEddy - 1];
    if (adapts_theta10() || theta10_nominal != 0.0)
      h.number(theta10_nominal).number(problem_.theta10_scale).number(problem_.theta10_step);
    return h;
  }

 private:
  sdk::Problem problem_;
};

}  // namespace r2r::plugins
