// Physical parameters of one device (case study §2), in the fixed order of ρ.
#pragma once

#include <array>
#include <string>

namespace r2r {

struct Rho {
  double m = 1.6e-3;            // armature mass, kg
  double k_s = 55.0;            // spring stiffness, N/m
  double z_s = 0.0181;          // spring rest position, m
  double c = 2.0e-5;            // viscous damping, N·s/m
  double k_g = 7.67e3;          // reluctance slope, H⁻¹/m
  double R_g0 = 3.88;           // gap reluctance at z = 0, H⁻¹
  double R_c0 = 1.35;           // core reluctance (unsaturated), H⁻¹
  double lambda_sat = 0.0229;   // saturation flux linkage, Wb
  double R = 50.0;              // coil resistance, Ω
  double z_min = 0.0;           // closed stop, m (not drawn, §8)
  double z_max = 1.0e-3;        // open stop, m (not drawn, §8)

  static constexpr int kDrawn = 9;  // components j = 0..8 of ρ drawn per device
  static Rho nominal() { return Rho{}; }

  // The nine drawn components in ρ order (m, k_s, z_s, c, k_g, R_g0, R_c0, λ_sat, R).
  std::array<double, kDrawn> vector() const;
  static Rho from_vector(const std::array<double, kDrawn>& v, double z_min = 0.0, double z_max = 1.0e-3);
  static const std::array<const char*, kDrawn>& names();

  // Empty when physically meaningful; otherwise which component is wrong and why.
  std::string validate() const;
};

}  // namespace r2r
