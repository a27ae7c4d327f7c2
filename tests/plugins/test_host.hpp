// The tests' stand-in for the runner: problems, synthetic costs and observations that encode them.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/model/rho.hpp"
#include "r2r/model/theta.hpp"

namespace r2r::test {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline StrategyProblem make_problem(Mapping mapping = Mapping::paper, const std::string& options = "",
                                    std::uint64_t seed = 7) {
  StrategyProblem p;
  p.theta_nominal = theta_of(Rho::nominal());
  p.mapping = mapping;
  p.options_yaml = options;
  p.seed = seed;
  return p;
}

// J(x) = Σ_k (x_k − x*_k)² on x = θ̂/θ_nom of the adapted components, with x*_k = 1 + offset_k.
struct SyntheticCost {
  StrategyProblem problem;
  std::vector<double> target;

  explicit SyntheticCost(const StrategyProblem& p) : problem(p) {
    const std::size_t n = p.adapted_or_default().size();
    for (std::size_t k = 0; k < n; ++k) target.push_back(1.0 + 0.03 * (static_cast<double>(k % 3) - 1.0) + 0.01 * static_cast<double>(k));
  }
  std::vector<double> x_of(const Theta& t) const {
    std::vector<double> x;
    for (int j : problem.adapted_or_default()) x.push_back(t(j) / problem.scale(j));
    return x;
  }
  double operator()(const Theta& t) const {
    double J = 0.0;
    const std::vector<double> x = x_of(t);
    for (std::size_t k = 0; k < x.size(); ++k) J += (x[k] - target[k]) * (x[k] - target[k]);
    return J;
  }
};

// One operation's buffers and the observation pointing into them. The observation encodes the cost J twice
// so that every strategy sees it whatever its cost: cost_im(i, y2_hat) = J (i = ŷ2 + sqrt(J f_s / n)) and
// v_c = v_c_first = J with an impact sensor. NaN/∞ J gives NaN samples and NaN impact speeds.
struct SyntheticOperation {
  static constexpr std::size_t kSamples = 800;
  static constexpr double kRate = 100e3;
  std::vector<double> i, y2_hat, u;
  Observation obs;

  SyntheticOperation(std::int64_t op, const Theta& asked, double J) : i(kSamples), y2_hat(kSamples), u(kSamples) {
    const double offset = std::isfinite(J) ? std::sqrt(J * kRate / static_cast<double>(kSamples)) : kNaN;
    for (std::size_t k = 0; k < kSamples; ++k) {
      y2_hat[k] = 0.1 + 1e-4 * static_cast<double>(k);
      i[k] = y2_hat[k] + offset;
      u[k] = 12.0;
    }
    obs.operation = op;
    obs.theta_asked = asked;
    obs.theta_used = asked;
    obs.i = i;
    obs.y2_hat = y2_hat;
    obs.u = u;
    obs.f_s = kRate;
    obs.closed_known = true;
    obs.closed_in_window = true;
    obs.impact_measured = true;
    obs.v_c = std::isfinite(J) ? J : kNaN;
    obs.v_c_first = obs.v_c;
    obs.R_hat = 50.0;
  }
  SyntheticOperation(const SyntheticOperation&) = delete;  // obs points into the buffers
};

inline bool bitwise_equal(const Theta& a, const Theta& b) { return std::memcmp(a.v.data(), b.v.data(), sizeof a.v) == 0; }

inline std::string describe(const Theta& t) {
  std::string s;
  for (int j = 1; j <= Theta::kSize; ++j) s += (j > 1 ? " " : "") + std::to_string(t(j));
  return s;
}

}  // namespace r2r::test

namespace r2r {
// gtest prints parameters with this instead of dumping their bytes.
inline void PrintTo(const StrategyPlugin& p, std::ostream* os) { *os << p.id << " (" << p.file.string() << ")"; }
}  // namespace r2r
