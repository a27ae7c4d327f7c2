// The `propose: twin` ask of the ceres strategy: once the fit has identified the device, the fitted model is a
// digital twin of it, and the θ̂ to ask is the one that minimises J_IM on the twin: the cost of §6 with the
// twin's current under u_ff(θ̂) in place of the device's. Under `stops` that is the fit itself (J = 0 at θ̂ = θ);
// under `paper`, where θ8, θ9 are asked nominal and J > 0 everywhere, it is the compromise R2R-IM's Nelder–Mead
// converges to in hundreds of operations, found without spending operations.
#pragma once

#include <vector>

#include "current_fit.hpp"
#include "r2r/control/timeline.hpp"

namespace r2r::plugins {

struct TwinProblem {
  Theta device;                      // the identified θ (θ1..θ9, θ7 = R̂): the twin is rho_of(device)
  Theta theta_nominal;               // the ask is θ_nom except its adapted components; θ7 = device(7)
  Theta scale;                       // of x: θ_nom,j; θ10: theta10_scale
  std::vector<int> adapted;          // 1-based θ indices of x
  std::vector<double> lower, upper;  // bounds on x
  Timeline timeline;
  SupplyLimits supply;
  double z_min = 0.0, z_max = 1e-3;  // m
};

struct TwinResult {
  bool ok = false;        // the solver ran from a feasible start
  std::vector<double> x;  // the minimiser (the start when !ok)
  double J = 0.0;         // J_IM on the twin at x, A²·s
};

// `evaluations` of Nelder–Mead on the twin's J from `start` (clamped into the bounds), then Levenberg–Marquardt on
// the twin's residual i_twin(u_ff(θ̂(x))) − ŷ2(θ̂(x)) from its best point, with the fit's numeric-difference step
// and iteration budget. Deterministic.
TwinResult minimise_on_twin(const TwinProblem& problem, const FitSettings& settings, const std::vector<double>& start,
                            int evaluations);

}  // namespace r2r::plugins
