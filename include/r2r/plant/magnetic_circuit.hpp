// The magnetic circuit of the simulated relay: the current law and the force of §2 with the eddy loop of §11.1
// and the curved gap reluctance of §11.2 as options. Public so that tests can check the laws themselves; the
// integrators of both plants evaluate exactly these functions. Off (ε = κ = 0) every function is the §2
// expression, operation for operation.
#pragma once

#include <cmath>
#include <string>

#include "r2r/model/rho.hpp"

namespace r2r {

struct DynamicsOptions {
  double eddy_epsilon = 0.0;  // ε = R/R_e of the short-circuited secondary (solid core), 1 (0: none)
  double gap_kappa = 0.0;     // κ of R_g(z) = R_g0 + k_g z / (1 + κ z/z_max), 1 (0: the linear gap of §2)
  bool active() const { return eddy_epsilon != 0.0 || gap_kappa != 0.0; }
  // "" when usable; else "key: message" lines (keys eddy.epsilon, gap.kappa).
  std::string validate() const;
};

struct MagneticCircuit {
  MagneticCircuit(const Rho& rho, const DynamicsOptions& o)
      : p(rho),
        epsilon(o.eddy_epsilon),
        kappa(o.gap_kappa),
        inv_lambda_sat(1.0 / rho.lambda_sat),
        inv_one_plus_eps(1.0 / (1.0 + o.eddy_epsilon)),
        kappa_over_z_max(o.gap_kappa / rho.z_max) {}

  Rho p;
  double epsilon, kappa;
  double inv_lambda_sat, inv_one_plus_eps, kappa_over_z_max;  // reciprocals: these run millions of times

  // R_g(z), 1/H.
  double gap_reluctance(double z) const {
    if (kappa == 0.0) return p.R_g0 + p.k_g * z;
    return p.R_g0 + p.k_g * z / (1.0 + kappa_over_z_max * z);
  }
  // ∂R_g/∂z = k_g / (1 + κ z/z_max)², 1/(H·m).
  double gap_slope(double z) const {
    if (kappa == 0.0) return p.k_g;
    const double d = 1.0 + kappa_over_z_max * z;
    return p.k_g / (d * d);
  }
  // The magnetizing current i_m = λ (R_g(z) + R_c0 / (1 − |λ|/λ_sat)), A (the coil current of §2).
  double magnetizing_current(double z, double lambda) const {
    if (kappa == 0.0) return lambda * (p.R_g0 + p.k_g * z + p.R_c0 / (1.0 - std::fabs(lambda) * inv_lambda_sat));
    return lambda * (gap_reluctance(z) + p.R_c0 / (1.0 - std::fabs(lambda) * inv_lambda_sat));
  }
  // The magnetic pull toward z_min, ½ λ² ∂R_g/∂z = ∂W_field/∂z at fixed λ, N.
  double magnetic_force(double z, double lambda) const {
    if (kappa == 0.0) return 0.5 * p.k_g * lambda * lambda;
    return 0.5 * gap_slope(z) * lambda * lambda;
  }
  // The same laws without the options (ε = κ = 0 by construction): the §2 expressions, no branches, for the
  // inner loop of the plant of §2 (FastIntegrator's plain path).
  double plain_current(double z, double lambda) const {
    return lambda * (p.R_g0 + p.k_g * z + p.R_c0 / (1.0 - std::fabs(lambda) * inv_lambda_sat));
  }
  double plain_force(double lambda) const { return 0.5 * p.k_g * lambda * lambda; }
  // λ̇ = (u − R i_m) / (1 + ε), Wb/s.
  double flux_rate(double z, double lambda, double u) const {
    if (epsilon == 0.0) return u - p.R * magnetizing_current(z, lambda);
    return (u - p.R * magnetizing_current(z, lambda)) * inv_one_plus_eps;
  }
  // The coil (terminal) current i = i_m + λ̇/R_e = i_m + ε λ̇ / R under the applied voltage u, A. It jumps by
  // ε Δu / (R (1 + ε)) when u does.
  double coil_current(double z, double lambda, double u) const {
    if (epsilon == 0.0) return magnetizing_current(z, lambda);
    const double i_m = magnetizing_current(z, lambda);
    return i_m + epsilon * ((u - p.R * i_m) * inv_one_plus_eps) / p.R;
  }
};

}  // namespace r2r
