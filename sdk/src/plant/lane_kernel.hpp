// The body of the lane step, for a vector of W doubles. Included only by the kernel files (lane_step_*.cpp), each
// compiled for its own instruction set: everything here has internal linkage (an unnamed namespace), so each
// kernel file gets its own copy and no function is shared between instruction sets. Nothing but types may be
// included here (a library's inline function would be compiled for AVX2 in one file and for the baseline in others).
#pragma once

#include "../vector_types.hpp"
#include "lane_step.hpp"

namespace r2r::lanes {
namespace {

// GCC's vector extensions (also Clang's): each operation is the elementwise IEEE operation of the scalar code,
// comparisons give lane masks (all ones or zero) and `m ? a : b` selects per lane, both sides computed. The
// kLanes lanes are G vectors, and each stage runs over all G before the next, so that the core overlaps G
// independent dependency chains. No FMA: the kernel files are compiled with -ffp-contract=off, and the x86
// targets here (SSE2, AVX2 without -mfma) have no fused multiply-add to contract into.
template <int W>
using Vectors = simd::Vectors<W>;

template <int W>
struct Kernel {
  static constexpr int G = kLanes / W;
  static_assert(kLanes % W == 0, "the lanes fill whole vectors");
  using V = typename Vectors<W>::V;
  using M = typename Vectors<W>::M;
  static_assert(sizeof(V) == W * sizeof(double) && sizeof(M) == sizeof(V));

  static V load(const Values& a, int g) {
    V v;
    __builtin_memcpy(&v, a.x + g * W, sizeof v);
    return v;
  }
  static M load(const Flags& a, int g) {
    M m;
    __builtin_memcpy(&m, a.x + g * W, sizeof m);
    return m;
  }
  static void store(V v, Values* a, int g) { __builtin_memcpy(a->x + g * W, &v, sizeof v); }
  static void store(M m, Flags* a, int g) { __builtin_memcpy(a->x + g * W, &m, sizeof m); }

  static V vabs(V x) { return reinterpret_cast<V>(reinterpret_cast<M>(x) & 0x7fffffffffffffffL); }  // std::fabs

  // RelayDynamics::rhs<true> at (z, v, λ), each lane in its own mode: a held lane's current sees the stop's z and
  // it gets ż = v̇ = 0. The scalar code's operations in its order; the mode selects.
  static void rhs(const Params& p, const States& y, int g, V z, V v, V lambda, V* dz, V* dv, V* dl) {
    const M free = load(y.free, g);
    const V zc = free ? z : load(y.stop, g);
    const V k_g = load(p.k_g, g);
    const V i = lambda * (load(p.R_g0, g) + k_g * zc +
                          load(p.R_c0, g) / (1.0 - vabs(lambda) * load(p.inv_lambda_sat, g)));
    const V force = -load(p.k_s, g) * (z - load(p.z_s, g)) - load(p.c, g) * v - 0.5 * k_g * lambda * lambda;
    *dl = load(y.u, g) - load(p.R, g) * i;
    *dz = free ? v : V{};
    *dv = free ? force * load(p.inv_m, g) : V{};
  }

  // RelayDynamics::admissible.
  static M admissible(const Params& p, int g, V z, V v, V lambda) {
    return (vabs(lambda) < load(p.lambda_sat, g)) & (vabs(z) < 1e3) & (vabs(v) < 1e6);
  }

  // FastIntegrator::rk4<true> (free lanes) and rk4_held<true> (held lanes) of step h for every lane, and whether
  // advance_with<true> would take that step as it is: every stage admissible (no halving), a free lane's velocity
  // keeps its sign (no turning point), and no event function of RelayDynamics::events at or below zero at the
  // end. rk4_held is the general step with ż = v̇ = 0 operation for operation (its z, v are base + c·0, checked
  // once), so one formula serves both.
  static void step(const Params& p, const States& y, Step* s) {
    V k1z[G], k1v[G], k1l[G], k2z[G], k2v[G], k2l[G], k3z[G], k3v[G], k3l[G], sz[G], sv[G], sl[G];
    M ok[G];
    for (int g = 0; g < G; ++g) {
      const V z = load(y.z, g), v = load(y.v, g), lambda = load(y.lambda, g);
      // The sample's current, with the state's z whatever the mode (the trace's i_m); its division is the first
      // stage's, which the compiler computes once.
      const V i = lambda * (load(p.R_g0, g) + load(p.k_g, g) * z +
                            load(p.R_c0, g) / (1.0 - vabs(lambda) * load(p.inv_lambda_sat, g)));
      store(i, &s->i_start, g);
      rhs(p, y, g, z, v, lambda, &k1z[g], &k1v[g], &k1l[g]);
      const V c = 0.5 * load(y.h, g);
      sz[g] = z + c * k1z[g], sv[g] = v + c * k1v[g], sl[g] = lambda + c * k1l[g];
      ok[g] = admissible(p, g, sz[g], sv[g], sl[g]);
    }
    for (int g = 0; g < G; ++g) {
      rhs(p, y, g, sz[g], sv[g], sl[g], &k2z[g], &k2v[g], &k2l[g]);
      const V c = 0.5 * load(y.h, g);
      sz[g] = load(y.z, g) + c * k2z[g], sv[g] = load(y.v, g) + c * k2v[g], sl[g] = load(y.lambda, g) + c * k2l[g];
      ok[g] &= admissible(p, g, sz[g], sv[g], sl[g]);
    }
    for (int g = 0; g < G; ++g) {
      rhs(p, y, g, sz[g], sv[g], sl[g], &k3z[g], &k3v[g], &k3l[g]);
      const V c = load(y.h, g);
      sz[g] = load(y.z, g) + c * k3z[g], sv[g] = load(y.v, g) + c * k3v[g], sl[g] = load(y.lambda, g) + c * k3l[g];
      ok[g] &= admissible(p, g, sz[g], sv[g], sl[g]);
    }
    for (int g = 0; g < G; ++g) {
      V k4z, k4v, k4l;
      rhs(p, y, g, sz[g], sv[g], sl[g], &k4z, &k4v, &k4l);
      const V w = load(y.h, g) / 6.0;
      const V v0 = load(y.v, g);
      const V z = load(y.z, g) + w * (k1z[g] + 2.0 * k2z[g] + 2.0 * k3z[g] + k4z);
      const V v = v0 + w * (k1v[g] + 2.0 * k2v[g] + 2.0 * k3v[g] + k4v);
      const V lambda = load(y.lambda, g) + w * (k1l[g] + 2.0 * k2l[g] + 2.0 * k3l[g] + k4l);
      ok[g] &= admissible(p, g, z, v, lambda);
      store(z, &s->z, g), store(v, &s->v, g), store(lambda, &s->lambda, g);

      const M free = load(y.free, g);
      const M turn = free & (((v0 > 0.0) & (v < 0.0)) | ((v0 < 0.0) & (v > 0.0)));
      // RelayDynamics::events<true>: an event is due where an active function is ≤ 0. A held lane's function is
      // net_force(stop, 0, λ), negated at the closed stop.
      const V k_g = load(p.k_g, g), z_min = load(p.z_min, g);
      const V force = -load(p.k_s, g) * (load(y.stop, g) - load(p.z_s, g)) - load(p.c, g) * 0.0 -
                      0.5 * k_g * lambda * lambda;
      const V leave = load(y.closed, g) ? -force : force;
      const V g_closed = z - z_min;
      const V g_open = load(p.z_max, g) - z;
      const V g_take_off = -(z - z_min - load(p.resolution, g));
      const V g_near = z - z_min - load(p.near_gap, g);
      const M free_event = (g_closed <= 0.0) | (g_open <= 0.0) | (load(y.armed, g) & (g_take_off <= 0.0)) |
                           (load(y.near, g) & (g_near <= 0.0));
      const M event = free ? free_event : (leave <= 0.0);
      store(ok[g] & ~turn & ~event, &s->plain, g);
    }
  }
};

}  // namespace
}  // namespace r2r::lanes
