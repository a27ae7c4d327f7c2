// The directions of x = θ̂/θ_nom that the cost can see (the `subspace` strategy's basis).
//
// A sensitivity matrix D (N samples × n adapted components, derivatives with respect to x_k = θ̂_k/θ_nom,k, the
// search's coordinates) at
// the current estimate gives the Fisher information F = Dᵀ D / f_s (A²·s); the eigenvectors of F whose
// eigenvalues pass the rule span the subspace in which the search runs, x = x_center + V ξ. Two choices of D:
//   prediction: D = ∂ŷ2/∂x, analytic (FlatController::sensitivity, columns scaled by θ_nom,k). What the model's
//               predicted current can see. Under `stops` it has an exact null direction (θ3, θ5, θ8, θ9 ∝ 1/c,
//               θ4 ∝ 1/c³, θ6 ∝ c leaves ŷ2 unchanged) along which J still changes: the plant answers u_ff,
//               which does change.
//   residual:   D = ∂(i − ŷ2)/∂x, the Jacobian of J's residual (so F is J's Gauss–Newton Hessian), with i the
//               current of the model device rho_of(θ̂_center) under u_ff(θ̂): central differences, relative step
//               1e-4 in x, 2n profiles and simulations (≈ 2 ms for n = 8).
// Both are evaluated at θ̂ = x_center, the best point told when the basis is refreshed.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "r2r/control/timeline.hpp"
#include "r2r/model/theta.hpp"

namespace r2r::plugins {

struct BasisRule {
  enum class Kind { relative, count };
  enum class Sensitivity { prediction, residual };
  Kind kind = Kind::relative;
  double threshold = 1e-6;   // relative: keep eigenvalues ≥ threshold × the largest
  std::size_t count = 3;     // count: keep the `count` largest (at most the dimension)
  Sensitivity sensitivity = Sensitivity::residual;
};

struct Basis {
  std::vector<double> V;            // n × r, column-major: direction c at [c·n, (c+1)·n), orthonormal
  std::size_t n = 0, r = 0;
  std::vector<double> eigenvalues;  // all n, largest first (A²·s), for reports; empty for the identity
  std::string why;                  // "" when computed from a sensitivity, else why the full space is used
};

// The full space (V = I): what the search uses when no sensitivity can be computed.
Basis identity_basis(std::size_t n);

// Where the sensitivity is taken: θ̂ (θ7 = the R̂ to model the device with), the geometry and the stops.
struct BasisPoint {
  Theta theta;
  Theta scale;                       // x_k = θ̂_k/scale_k (θ_nom,k; θ10: theta10_scale): columns scale_k ∂/∂θ̂_k
  Timeline timeline;
  SupplyLimits supply;
  double z_min = 0.0, z_max = 1e-3;  // m
};

// The basis at `at` for the adapted components (1-based θ indices) under `rule`. When the geometry is unusable
// or θ̂ (or a difference point) is infeasible there, returns the identity with `why` set. Eigenvectors are
// signed so that their largest-magnitude component is positive: the same inputs give the same bits.
Basis sensitivity_basis(const BasisPoint& at, const std::vector<int>& adapted, const BasisRule& rule);

}  // namespace r2r::plugins
