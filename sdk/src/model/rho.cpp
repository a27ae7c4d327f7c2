#include "r2r/model/rho.hpp"

namespace r2r {

std::array<double, Rho::kDrawn> Rho::vector() const { return {m, k_s, z_s, c, k_g, R_g0, R_c0, lambda_sat, R}; }

Rho Rho::from_vector(const std::array<double, kDrawn>& v, double z_min, double z_max) {
  Rho r;
  r.m = v[0];
  r.k_s = v[1];
  r.z_s = v[2];
  r.c = v[3];
  r.k_g = v[4];
  r.R_g0 = v[5];
  r.R_c0 = v[6];
  r.lambda_sat = v[7];
  r.R = v[8];
  r.z_min = z_min;
  r.z_max = z_max;
  return r;
}

const std::array<const char*, Rho::kDrawn>& Rho::names() {
  static const std::array<const char*, kDrawn> n{"m", "k_s", "z_s", "c", "k_g", "R_g0", "R_c0", "lambda_sat", "R"};
  return n;
}

}  // namespace r2r
