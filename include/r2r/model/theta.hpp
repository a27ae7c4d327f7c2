// Parameters θ of the identifiable flat model (case study §3) and the map φ: ρ → θ.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "r2r/model/rho.hpp"

namespace r2r {

// θ1..θ9 stored 1-based through operator(): θ(1) = k_s/m ... θ(7) = R, θ(8) = x1_open, θ(9) = x1_closed.
struct Theta {
  static constexpr int kSize = 9;
  std::array<double, kSize> v{};

  double& operator()(int j) { return v[static_cast<std::size_t>(j - 1)]; }
  double operator()(int j) const { return v[static_cast<std::size_t>(j - 1)]; }
  bool all_finite() const;
  static const std::array<const char*, kSize>& names();  // "theta1" .. "theta9"
};

// φ of §3 including the stop coordinates θ8 = R_g0 + k_g z_max, θ9 = R_g0 + k_g z_min.
Theta theta_of(const Rho& rho);

// The inverse of φ given the stops: the device whose identifiable model is θ (θ1..θ9 all used). With the stops
// known this is one-to-one (§3): k_g = (θ8 − θ9)/(z_max − z_min), R_g0 = θ9 − k_g z_min, m = k_g²/θ4, ...
Rho rho_of(const Theta& theta, double z_min, double z_max);

// How the stroke is mapped into x1 (§4).
enum class Mapping {
  paper,  // x1_ref from the nominal R_g0, k_g: θ8, θ9 fixed at their nominal values
  stops,  // θ8, θ9 are adapted like θ1..θ6
};
const char* to_string(Mapping m);
bool parse_mapping(const std::string& s, Mapping* out);

// The components adapted by default under a mapping: θ1..θ6, plus θ8, θ9 under `stops`.
std::vector<int> default_adapted(Mapping m);

}  // namespace r2r
