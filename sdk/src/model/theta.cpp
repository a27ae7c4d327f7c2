#include "r2r/model/theta.hpp"

#include <cmath>

namespace r2r {

bool Theta::all_finite() const {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

const std::array<const char*, Theta::kSize>& Theta::names() {
  static const std::array<const char*, kSize> n{"theta1", "theta2", "theta3", "theta4", "theta5",
                                                "theta6", "theta7", "theta8", "theta9"};
  return n;
}

Theta theta_of(const Rho& r) {
  Theta th;
  th(1) = r.k_s / r.m;
  th(2) = r.c / r.m;
  th(3) = -r.k_s * (r.k_g * r.z_s + r.R_g0) / r.m;
  th(4) = r.k_g * r.k_g / r.m;
  th(5) = r.R_c0;
  th(6) = r.lambda_sat;
  th(7) = r.R;
  th(8) = r.R_g0 + r.k_g * r.z_max;
  th(9) = r.R_g0 + r.k_g * r.z_min;
  return th;
}

Rho rho_of(const Theta& th, double z_min, double z_max) {
  Rho r;
  r.z_min = z_min;
  r.z_max = z_max;
  r.k_g = (th(8) - th(9)) / (z_max - z_min);
  r.R_g0 = th(9) - r.k_g * z_min;
  r.m = r.k_g * r.k_g / th(4);
  r.k_s = th(1) * r.m;
  r.c = th(2) * r.m;
  // θ3 = −k_s (k_g z_s + R_g0)/m  ⇒  z_s = (−θ3/θ1 − R_g0)/k_g.
  r.z_s = (-th(3) / th(1) - r.R_g0) / r.k_g;
  r.R_c0 = th(5);
  r.lambda_sat = th(6);
  r.R = th(7);
  return r;
}

const char* to_string(Mapping m) { return m == Mapping::paper ? "paper" : "stops"; }

bool parse_mapping(const std::string& s, Mapping* out) {
  if (s == "paper") {
    *out = Mapping::paper;
    return true;
  }
  if (s == "stops") {
    *out = Mapping::stops;
    return true;
  }
  return false;
}

std::vector<int> default_adapted(Mapping m) {
  if (m == Mapping::stops) return {1, 2, 3, 4, 5, 6, 8, 9};
  return {1, 2, 3, 4, 5, 6};
}

}  // namespace r2r
