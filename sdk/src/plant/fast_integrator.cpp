#include "fast_integrator.hpp"

#include <algorithm>
#include <cmath>

namespace r2r {

using detail::kEventCount;
using detail::State;

FastIntegrator::FastIntegrator(const Rho& rho, const ContactOptions& contact, const DynamicsOptions& dynamics,
                               const Timeline& timeline, int substeps)
    : HybridIntegrator(rho, contact, dynamics, timeline), h_(timeline.dt() / substeps) {}

// The voltage of a stage at time t: the interval's constant on the plain path.
template <bool kPlain>
static double stage_voltage(const AppliedVoltage& u, double t) {
  if constexpr (kPlain) return u.target;
  return u.at(t);
}

// Classical RK4. The voltage enters each stage at the stage's time (u1 at t, u2 at t + h/2 for the two middle
// stages, u4 at t + h); without a driver lag the three are the same constant and the step is the plain RK4 of
// a constant input. Every operation is written out so that a lock-step version can repeat it exactly.
// kPlain (ε = κ = 0, no lag: the plant of §2) drops the options' branches from the inner loop; the arithmetic
// is the same either way.
template <bool kPlain>
bool FastIntegrator::rk4(Mode mode, const State& y, double t, const AppliedVoltage& u, double h, State* out) const {
  if (mode != Mode::free) return rk4_held<kPlain>(mode, y, t, u, h, out);
  const double u1 = stage_voltage<kPlain>(u, t), u2 = stage_voltage<kPlain>(u, t + 0.5 * h),
               u4 = stage_voltage<kPlain>(u, t + h);
  State k1, k2, k3, k4, s;
  auto stage = [&](const State& base, const State& k, double c) {
    for (int i = 0; i < 3; ++i) s[i] = base[i] + c * k[i];
    return dyn_.admissible(s);
  };
  dyn_.rhs<kPlain>(mode, y, u1, &k1);
  if (!stage(y, k1, 0.5 * h)) return false;
  dyn_.rhs<kPlain>(mode, s, u2, &k2);
  if (!stage(y, k2, 0.5 * h)) return false;
  dyn_.rhs<kPlain>(mode, s, u2, &k3);
  if (!stage(y, k3, h)) return false;
  dyn_.rhs<kPlain>(mode, s, u4, &k4);
  for (int i = 0; i < 3; ++i) (*out)[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  return dyn_.admissible(*out);
}

// The general step above in a held mode, where rhs() gives ż = v̇ = 0: only the flux is integrated. Every
// operation on λ is the one the general step performs, and z, v get the general step's `+ 0` (which only turns a
// −0 into +0), so the result is bit-identical at a third of the cost: about 45 % of an operation is held.
template <bool kPlain>
bool FastIntegrator::rk4_held(Mode mode, const State& y, double t, const AppliedVoltage& u, double h,
                              State* out) const {
  const double z = mode == Mode::held_closed ? dyn_.p.z_min : dyn_.p.z_max;
  const double z0 = y[0] + 0.0, v0 = y[1] + 0.0;  // every stage and the result: base + c·0
  if (!(std::fabs(z0) < 1e3 && std::fabs(v0) < 1e6)) return false;
  const double u1 = stage_voltage<kPlain>(u, t), u2 = stage_voltage<kPlain>(u, t + 0.5 * h),
               u4 = stage_voltage<kPlain>(u, t + h);
  auto flux_rate = [&](double lambda, double uk) { return dyn_.flux_rate<kPlain>(z, lambda, uk); };
  auto admissible = [&](double lambda) { return std::fabs(lambda) < dyn_.p.lambda_sat; };
  const double k1 = flux_rate(y[2], u1);
  const double s1 = y[2] + 0.5 * h * k1;
  if (!admissible(s1)) return false;
  const double k2 = flux_rate(s1, u2);
  const double s2 = y[2] + 0.5 * h * k2;
  if (!admissible(s2)) return false;
  const double k3 = flux_rate(s2, u2);
  const double s3 = y[2] + h * k3;
  if (!admissible(s3)) return false;
  const double k4 = flux_rate(s3, u4);
  (*out)[0] = z0;
  (*out)[1] = v0;
  (*out)[2] = y[2] + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  return admissible((*out)[2]);
}

template <bool kPlain>
double FastIntegrator::locate(Mode mode, const State& y, double t, const AppliedVoltage& u, int e, bool armed,
                              bool near, double lo, double g_lo, double hi, double g_hi) const {
  // Illinois (modified regula falsi): superlinear, and the bracket [lo, hi] always keeps g(lo) > 0 ≥ g(hi).
  const double tol = 1e-9 * (hi - lo) + 1e-18;
  std::array<double, kEventCount> g;
  State ym;
  int side = 0;
  for (int it = 0; it < 100 && hi - lo > tol; ++it) {
    double m = hi - g_hi * (hi - lo) / (g_hi - g_lo);
    if (!(m > lo && m < hi)) m = 0.5 * (lo + hi);
    if (!rk4<kPlain>(mode, y, t, u, m, &ym)) {
      hi = m;  // inadmissible states lie past the crossing of interest only in pathological cases; shrink
      continue;
    }
    dyn_.events<kPlain>(mode, ym, armed, near, &g);
    const double gm = g[static_cast<std::size_t>(e)];
    if (gm > 0.0) {
      lo = m, g_lo = gm;
      if (side == -1) g_hi *= 0.5;
      side = -1;
    } else {
      hi = m, g_hi = gm;
      if (side == +1) g_lo *= 0.5;
      side = +1;
    }
  }
  return hi;
}

int FastIntegrator::advance(Mode mode, const AppliedVoltage& u, double t_end, bool armed, bool near, double* t,
                            State* y) {
  if (dyn_.plain() && u.inv_tau == 0.0) return advance_with<true>(mode, u, t_end, armed, near, t, y);
  return advance_with<false>(mode, u, t_end, armed, near, t, y);
}

template <bool kPlain>
int FastIntegrator::advance_with(Mode mode, const AppliedVoltage& u, double t_end, bool armed, bool near, double* t,
                                 State* y) {
  std::array<double, kEventCount> ga, gb;
  State yb;
  dyn_.events<kPlain>(mode, *y, armed, near, &ga);
  while (t_end - *t > 1e-15) {
    double h = std::min(h_, t_end - *t);
    int halvings = 0;
    while (!rk4<kPlain>(mode, *y, *t, u, h, &yb)) {
      h *= 0.5;  // the flux came too close to saturation for this step: refine
      if (++halvings > 60) return -1;
    }
    // A velocity reversal inside the step may hide a lift-and-retouch: end the step at the turning point.
    if (mode == Mode::free && (((*y)[1] > 0.0 && yb[1] < 0.0) || ((*y)[1] < 0.0 && yb[1] > 0.0))) {
      const double h_turn = h * (*y)[1] / ((*y)[1] - yb[1]);
      if (h_turn > 1e-3 * h && h_turn < h && rk4<kPlain>(mode, *y, *t, u, h_turn, &yb)) h = h_turn;
    }
    dyn_.events<kPlain>(mode, yb, armed, near, &gb);
    double best = h;
    int which = -1;
    for (int e = 0; e < kEventCount; ++e) {
      const auto s = static_cast<std::size_t>(e);
      if (!(gb[s] <= 0.0)) continue;
      double lo = 0.0, g_lo = ga[s];
      if (!(g_lo > 0.0)) {
        // Started on the surface (just left a stop): a crossing exists only if the function rose inside.
        if (!(e == detail::kImpactClosed && mode == Mode::free)) continue;
        bool found = false;
        for (int j = 1; j < 8 && !found; ++j) {
          State yj;
          std::array<double, kEventCount> gj;
          if (!rk4<kPlain>(mode, *y, *t, u, h * j / 8.0, &yj)) break;
          dyn_.events<kPlain>(mode, yj, armed, near, &gj);
          if (gj[s] > 0.0) lo = h * j / 8.0, g_lo = gj[s], found = true;
        }
        if (!found) continue;  // left and returned within noise: HybridIntegrator handles it at the interval end
      }
      const double tau = locate<kPlain>(mode, *y, *t, u, e, armed, near, lo, g_lo, h, gb[s]);
      if (tau < best || which < 0) best = tau, which = e;
    }
    if (which >= 0) {
      if (best < h) rk4<kPlain>(mode, *y, *t, u, best, &yb);
      *y = yb;
      *t += best;
      return which;
    }
    *y = yb;
    *t += h;
    ga = gb;
  }
  return -1;
}

}  // namespace r2r
