#include "r2r/control/flat_inversion.hpp"

#include <cmath>
#include <cstdio>

#include "r2r/control/smoothstep.hpp"

namespace r2r {

const char* to_string(Phase p) {
  switch (p) {
    case Phase::pre_flux: return "pre-flux";
    case Phase::motion: return "motion";
    case Phase::hold: return "hold";
  }
  return "?";
}

namespace {

std::string format(const char* fmt, double a, double b = 0.0, double c = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

}  // namespace

FlatInversion::Shape FlatInversion::shape(double t) const {
  Shape sh;
  if (t < tl_.t_p) {
    sh.phase = Phase::pre_flux;
    const auto s = smoothstep(t / tl_.t_p);
    sh.a = s[0];
    sh.a_dot = s[1] / tl_.t_p;
  } else if (t <= tl_.t_ref()) {
    sh.phase = Phase::motion;
    const double T = tl_.T;
    const auto s = smoothstep((t - tl_.t_p) / T);
    sh.s0 = s[0], sh.s1 = s[1] / T, sh.s2 = s[2] / (T * T), sh.s3 = s[3] / (T * T * T);
  } else {
    sh.phase = Phase::hold;
    const auto s = smoothstep((t - tl_.t_ref()) / tl_.margin_ramp);
    sh.a = 1.0 + tl_.margin * s[0];
    sh.a_dot = tl_.margin * s[1] / tl_.margin_ramp;
  }
  return sh;
}

FlatInversion::Reference FlatInversion::reference(const Theta& th, const Shape& sh) {
  Reference r;
  r.phase = sh.phase;
  r.a = sh.a;
  r.a_dot = sh.a_dot;
  if (sh.phase == Phase::pre_flux) {
    r.x1 = th(8);
    r.dx1_d8 = 1.0;
  } else if (sh.phase == Phase::motion) {
    // Both mappings of §4 are x1 = θ8 + (θ9 − θ8) s(τ), τ = (t − t_p)/T.
    const double span = th(9) - th(8);
    r.x1 = th(8) + span * sh.s0;
    r.x1d = span * sh.s1;
    r.x1dd = span * sh.s2;
    r.x1ddd = span * sh.s3;
    r.dx1_d8 = 1.0 - sh.s0, r.dx1d_d8 = -sh.s1, r.dx1dd_d8 = -sh.s2, r.dx1ddd_d8 = -sh.s3;
    r.dx1_d9 = sh.s0, r.dx1d_d9 = sh.s1, r.dx1dd_d9 = sh.s2, r.dx1ddd_d9 = sh.s3;
  } else {
    r.x1 = th(9);
    r.dx1_d9 = 1.0;
  }
  return r;
}

namespace {

// Force balance ½ θ4 x3² = −θ1 x1 − θ2 ẋ1 − θ3 − ẍ1 =: q (H⁻¹/s²).
double balance(const Theta& th, const FlatInversion::Reference& r) { return -th(1) * r.x1 - th(2) * r.x1d - th(3) - r.x1dd; }

bool radicand_ok(const Theta& th, double q, double x1, std::string* why) {
  if (q > 0.0) return true;
  if (why)
    *why = format("radicand 2(-theta1 x1 - theta2 x1' - theta3 - x1'')/theta4 = %.6g is not positive "
                  "(x1 = %.6g H^-1): the magnetic force cannot balance the spring",
                  2.0 * q / th(4), x1);
  return false;
}

bool below_saturation(const Theta& th, double x3, std::string* why) {
  if (x3 < th(6)) return true;
  if (why) *why = format("x3 = %.6g Wb reaches theta6 = lambda_sat = %.6g Wb (saturation)", x3, th(6));
  return false;
}

}  // namespace

bool FlatInversion::at(const Theta& th, const Shape& sh, FlatPoint* out, std::string* why) const {
  const Reference r = reference(th, sh);
  FlatPoint& p = *out;
  p.phase = r.phase;
  p.x1 = r.x1;
  p.x1_dot = r.x1d;
  p.q = balance(th, r);
  if (!radicand_ok(th, p.q, r.x1, why)) return false;
  const double q_dot = -th(1) * r.x1d - th(2) * r.x1dd - r.x1ddd;
  const double X = std::sqrt(2.0 * p.q / th(4));
  p.x3 = r.a * X;
  // d/dt (a X) = ȧ X + a q̇ / (θ4 X); in the held phases q̇ = 0, in motion a = 1.
  p.x3_dot = r.a_dot * X + r.a * q_dot / (th(4) * X);
  if (!below_saturation(th, p.x3, why)) return false;
  p.y2 = p.x3 * (r.x1 + th(5) / (1.0 - p.x3 / th(6)));
  // Extended model: the eddy loop adds θ10 ẋ3 to the coil current. θ10 = 0 skips it, so that §3's model is
  // evaluated by exactly its own operations.
  if (th(Theta::kEddy) != 0.0) p.y2 += th(Theta::kEddy) * p.x3_dot;
  p.u = p.x3_dot + th(7) * p.y2;
  return true;
}

bool FlatInversion::gradient(const Theta& th, const Shape& sh, std::array<double, Theta::kSize>* dy2,
                             std::string* why) const {
  const Reference r = reference(th, sh);
  const double q = balance(th, r);
  if (!radicand_ok(th, q, r.x1, why)) return false;
  const double X = std::sqrt(2.0 * q / th(4));
  const double x3 = r.a * X;
  if (!below_saturation(th, x3, why)) return false;
  // ∂q/∂θ_j (θ5, θ6, θ7, θ10 do not enter q).
  std::array<double, Theta::kSize> dq{};
  dq[0] = -r.x1;
  dq[1] = -r.x1d;
  dq[2] = -1.0;
  dq[7] = -th(1) * r.dx1_d8 - th(2) * r.dx1d_d8 - r.dx1dd_d8;
  dq[8] = -th(1) * r.dx1_d9 - th(2) * r.dx1d_d9 - r.dx1dd_d9;
  const std::array<double, Theta::kSize> dx1{0, 0, 0, 0, 0, 0, 0, r.dx1_d8, r.dx1_d9, 0};
  const double w = 1.0 / (1.0 - x3 / th(6));
  const double dy2_dx3 = r.x1 + th(5) * w * w;  // d/dx3 [x3 (x1 + θ5/(1 − x3/θ6))]
  std::array<double, Theta::kSize> dX{};
  for (int j = 0; j < Theta::kSize; ++j) {
    // X = sqrt(2q/θ4): ∂X = X/(2q) ∂q − X/(2θ4) ∂θ4.
    dX[static_cast<std::size_t>(j)] = X / (2.0 * q) * dq[static_cast<std::size_t>(j)];
    if (j == 3) dX[3] -= X / (2.0 * th(4));
    (*dy2)[static_cast<std::size_t>(j)] = dy2_dx3 * r.a * dX[static_cast<std::size_t>(j)] + x3 * dx1[static_cast<std::size_t>(j)];
  }
  (*dy2)[4] += x3 * w;                                   // ∂/∂θ5
  (*dy2)[5] += -th(5) * x3 * x3 * w * w / (th(6) * th(6));  // ∂/∂θ6
  // Extended model, î = ŷ2 + θ10 ẋ3 with ẋ3 = ȧ X + a q̇/(θ4 X):
  //   ∂î/∂θ10 = ẋ3,   ∂î/∂θ_j += θ10 ∂ẋ3/∂θ_j,
  //   ∂ẋ3 = ȧ ∂X + a ∂q̇/(θ4 X) − a q̇ ∂θ4/(θ4² X) − a q̇ ∂X/(θ4 X²),   q̇ = −θ1 ẋ1 − θ2 ẍ1 − x1⁽³⁾.
  const double q_dot = -th(1) * r.x1d - th(2) * r.x1dd - r.x1ddd;
  const double x3_dot = r.a_dot * X + r.a * q_dot / (th(4) * X);
  const double theta10 = th(Theta::kEddy);
  (*dy2)[Theta::kEddy - 1] = x3_dot;
  if (theta10 != 0.0) {
    std::array<double, Theta::kSize> dq_dot{};
    dq_dot[0] = -r.x1d;
    dq_dot[1] = -r.x1dd;
    dq_dot[7] = -th(1) * r.dx1d_d8 - th(2) * r.dx1dd_d8 - r.dx1ddd_d8;
    dq_dot[8] = -th(1) * r.dx1d_d9 - th(2) * r.dx1dd_d9 - r.dx1ddd_d9;
    for (int j = 0; j < Theta::kEddy - 1; ++j) {
      const auto u = static_cast<std::size_t>(j);
      double d = r.a_dot * dX[u] + r.a * dq_dot[u] / (th(4) * X) - r.a * q_dot * dX[u] / (th(4) * X * X);
      if (j == 3) d -= r.a * q_dot / (th(4) * th(4) * X);
      (*dy2)[u] += theta10 * d;
    }
  }
  return true;
}

Feasibility check_theta(const Theta& th) {
  Feasibility f;
  auto fail = [&](std::string r) {
    f.feasible = false;
    f.reason = std::move(r);
    return f;
  };
  for (int j = 1; j <= Theta::kSize; ++j)
    if (!std::isfinite(th(j))) return fail(std::string(Theta::names()[static_cast<std::size_t>(j - 1)]) + " is not finite");
  if (!(th(4) > 0)) return fail(format("theta4 = k_g^2/m = %.6g must be positive", th(4)));
  if (!(th(5) >= 0)) return fail(format("theta5 = R_c0 = %.6g must not be negative", th(5)));
  if (!(th(6) > 0)) return fail(format("theta6 = lambda_sat = %.6g must be positive", th(6)));
  if (!(th(7) > 0)) return fail(format("theta7 = R = %.6g must be positive", th(7)));
  if (!(th(Theta::kEddy) >= 0)) return fail(format("theta10 = 1/R_e = %.6g S must not be negative", th(Theta::kEddy)));
  return f;
}

}  // namespace r2r
