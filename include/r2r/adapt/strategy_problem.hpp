// What the host hands a strategy at creation (case study §5, §7), in host types; becomes an r2r_problem.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "r2r/control/measurement_chain.hpp"
#include "r2r/control/timeline.hpp"
#include "r2r/defaults.hpp"
#include "r2r/model/theta.hpp"

namespace r2r {

// The search coordinate of adapted component j is x_j = θ̂_j/scale(j): θ̂_j/θ_nom,j for θ1..θ9 (§7), θ̂10 in
// units of theta10_scale (§11: θ10,nom is 0 unless an eddy loop is assumed).
struct StrategyProblem {
  Theta theta_nominal;                // θ_nom (θ10,nom included); also the value of every non-adapted component
  Mapping mapping = Mapping::paper;
  bool eddy = false;                  // the extended model: θ10 may be adapted (and is by default)
  std::vector<int> adapted;           // 1-based θ indices; empty: default_adapted(mapping, eddy)
  std::vector<double> lower;          // per adapted component, on x; empty: defaults::kBoundLower (θ10: kTheta10*)
  std::vector<double> upper;          // empty: defaults::kBoundUpper
  double initial_step = defaults::kSimplexStep;   // in x, θ1..θ9
  double theta10_scale = defaults::kTheta10Scale; // S per unit of x10
  double theta10_step = defaults::kTheta10Step;   // initial step in x10, units
  std::uint64_t seed = 0;
  std::string options_yaml;           // the strategy's own options, passed verbatim
  Timeline timeline;
  SupplyLimits supply;
  double z_min = 0.0;                 // nominal stops, m
  double z_max = 1.0e-3;
  // The model's current sensor (model.chain.current_sensor): the stages the observation's i and ŷ2 are seen
  // through, for a strategy that predicts the current itself (ABI 1.2). Identity: none.
  ChainSensorOptions sensor;

  double scale(int j) const { return j == Theta::kEddy ? theta10_scale : theta_nominal(j); }
  bool adapts(int j) const;

  // The adapted components and bounds with the defaults filled in.
  std::vector<int> adapted_or_default() const;
  std::vector<double> lower_or_default() const;
  std::vector<double> upper_or_default() const;

  // Empty when consistent; otherwise every problem, one per line.
  std::string validate() const;

  // Whether every adapted component of theta_hat lies in its bounds (x_j = θ̂_j/scale(j) in [lower, upper]).
  // On false, *first_violation (if given) is the 1-based θ index of the first component outside.
  bool in_bounds(const Theta& theta_hat, int* first_violation = nullptr) const;
};

}  // namespace r2r
