// Parameters θ of the identifiable flat model (case study §3) and the map φ: ρ → θ.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "r2r/defaults.hpp"
#include "r2r/model/rho.hpp"

namespace r2r {

// θ1..θ10 stored 1-based through operator(): θ(1) = k_s/m ... θ(7) = R, θ(8) = x1_open, θ(9) = x1_closed,
// θ(10) = 1/R_e, the eddy loop's conductance of the extended model (§11; S). θ10 = 0 is the model of §3 exactly.
struct Theta {
  static constexpr int kSize = 10;
  static constexpr int kEddy = 10;  // the index of θ10
  std::array<double, kSize> v{};

  double& operator()(int j) { return v[static_cast<std::size_t>(j - 1)]; }
  double operator()(int j) const { return v[static_cast<std::size_t>(j - 1)]; }
  bool all_finite() const;
  static const std::array<const char*, kSize>& names();  // "theta1" .. "theta10"
};

// φ of §3 including the stop coordinates θ8 = R_g0 + k_g z_max, θ9 = R_g0 + k_g z_min; θ10 = 0 (ρ has no eddy
// loop: a plant's eddy loop is an effect of the simulator, θ10 = ε/R of it).
Theta theta_of(const Rho& rho);

// The inverse of φ given the stops: the device whose identifiable model is θ (θ1..θ9 all used; θ10 is not a
// component of ρ). With the stops known this is one-to-one (§3): k_g = (θ8 − θ9)/(z_max − z_min),
// R_g0 = θ9 − k_g z_min, m = k_g²/θ4, ...
Rho rho_of(const Theta& theta, double z_min, double z_max);

// How the stroke is mapped into x1 (§4).
enum class Mapping {
  paper,  // x1_ref from the nominal R_g0, k_g: θ8, θ9 fixed at their nominal values
  stops,  // θ8, θ9 are adapted like θ1..θ6
};
const char* to_string(Mapping m);
bool parse_mapping(const std::string& s, Mapping* out);

// The model of the controller and predictor (§3, §11 "Extended model"): the plain identifiable model, or the
// extended one with the eddy loop θ10. Independent of the mapping.
struct ModelOptions {
  bool eddy = false;                                         // θ10 is part of the model (and adapted by default)
  double theta10_nominal = 0.0;                              // θ10,nom, S: also its value when not adapted
  double theta10_scale = defaults::kTheta10Scale;            // S per unit: a strategy searches x10 = θ̂10/scale
  double theta10_lower = defaults::kTheta10BoundLower;       // bounds on x10, units
  double theta10_upper = defaults::kTheta10BoundUpper;
  double theta10_step = defaults::kTheta10Step;              // initial step in x10, units
  // "" when consistent; else one "key: message" per line (keys "eddy", "theta10_nominal", ...).
  std::string validate() const;
};

// The components adapted by default under a mapping: θ1..θ6, plus θ8, θ9 under `stops`, plus θ10 when the
// model is extended.
std::vector<int> default_adapted(Mapping m, bool eddy = false);

}  // namespace r2r
