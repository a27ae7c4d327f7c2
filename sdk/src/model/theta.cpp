#include "r2r/model/theta.hpp"

#include <cmath>
#include <cstdio>

namespace r2r {

bool Theta::all_finite() const {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

const std::array<const char*, Theta::kSize>& Theta::names() {
  static const std::array<const char*, kSize> n{"theta1", "theta2", "theta3", "theta4", "theta5",
                                                "theta6", "theta7", "theta8", "theta9", "theta10"};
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
  th(10) = 0.0;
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

std::vector<int> default_adapted(Mapping m, bool eddy) {
  std::vector<int> a{1, 2, 3, 4, 5, 6};
  if (m == Mapping::stops) a.insert(a.end(), {8, 9});
  if (eddy) a.push_back(Theta::kEddy);
  return a;
}

std::string ModelOptions::validate() const {
  std::string out;
  const auto problem = [&](const std::string& key, const std::string& message) {
    out += key + ": " + message + "\n";
  };
  const auto num = [](double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", x);
    return std::string(buf);
  };
  if (!(std::isfinite(theta10_nominal) && theta10_nominal >= 0.0))
    problem("theta10_nominal", "must be >= 0 S (a conductance), got " + num(theta10_nominal));
  if (!(std::isfinite(theta10_scale) && theta10_scale > 0.0))
    problem("theta10_scale", "must be > 0 S, got " + num(theta10_scale));
  if (!(std::isfinite(theta10_lower) && std::isfinite(theta10_upper) && 0.0 <= theta10_lower &&
        theta10_lower < theta10_upper))
    problem("theta10_bounds", "need 0 <= lower < upper (units of theta10_scale), got [" + num(theta10_lower) + ", " +
                                  num(theta10_upper) + "]");
  else if (std::isfinite(theta10_nominal) && std::isfinite(theta10_scale) && theta10_scale > 0.0) {
    const double start = theta10_nominal / theta10_scale;
    if (!(theta10_lower <= start && start <= theta10_upper))
      problem("theta10_bounds", "must contain the start theta10_nominal/theta10_scale = " + num(start) +
                                    " units (operation 1 uses theta10_nominal)");
  }
  if (!(std::isfinite(theta10_step) && theta10_step > 0.0))
    problem("theta10_step", "must be > 0 units, got " + num(theta10_step));
  if (!eddy && theta10_nominal != 0.0)
    problem("theta10_nominal", "is " + num(theta10_nominal) + " S but model.eddy is false (theta10 = 0 is the model of section 3)");
  return out;
}

}  // namespace r2r
