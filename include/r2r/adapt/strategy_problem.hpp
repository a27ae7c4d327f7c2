// What the host hands a strategy at creation (case study §5, §7), in host types; becomes an r2r_problem.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "r2r/control/timeline.hpp"
#include "r2r/defaults.hpp"
#include "r2r/model/theta.hpp"

namespace r2r {

struct StrategyProblem {
  Theta theta_nominal;                // θ_nom; also the value asked for every non-adapted component
  Mapping mapping = Mapping::paper;
  std::vector<int> adapted;           // 1-based θ indices; empty: default_adapted(mapping)
  std::vector<double> lower;          // per adapted component, on x = θ̂/θ_nom; empty: defaults::kBoundLower
  std::vector<double> upper;          // empty: defaults::kBoundUpper
  double initial_step = defaults::kSimplexStep;
  std::uint64_t seed = 0;
  std::string options_yaml;           // the strategy's own options, passed verbatim
  Timeline timeline;
  SupplyLimits supply;
  double z_min = 0.0;                 // nominal stops, m
  double z_max = 1.0e-3;

  // The adapted components and bounds with the defaults filled in.
  std::vector<int> adapted_or_default() const;
  std::vector<double> lower_or_default() const;
  std::vector<double> upper_or_default() const;

  // Empty when consistent; otherwise every problem, one per line.
  std::string validate() const;

  // Whether every adapted component of theta_hat lies in its bounds (x_j = θ̂_j/θ_nom,j in [lower, upper]).
  // On false, *first_violation (if given) is the 1-based θ index of the first component outside.
  bool in_bounds(const Theta& theta_hat, int* first_violation = nullptr) const;
};

}  // namespace r2r
