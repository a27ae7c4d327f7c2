// The body of the phase evaluation, for a vector of W doubles. Included only by the kernel files
// (inversion_phase_*.cpp), each compiled for its own instruction set: everything here has internal linkage, and
// no function of another header is used but the compiler's intrinsics (always inlined, never emitted), so no
// function is shared between instruction sets.
#pragma once

#include "../vector_types.hpp"
#include "inversion_phase.hpp"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace r2r::inversion {
namespace {

// GCC's vector extensions (also Clang's): each operator is the elementwise IEEE operation, so the expressions of
// FlatInversion::at and held_point written in their order give their bits in every lane (the kernel files are
// compiled with -ffp-contract=off; sqrtpd is correctly rounded like sqrtsd). The instants of a phase are
// independent, so W of them are evaluated at once, and the phase's last instants (fewer than W) by the same
// template on a double (the vector types: ../vector_types.hpp).
template <int W>
using Vectors = simd::Vectors<W>;

// Square root (std::sqrt) of a double and of each lane (sqrtpd, correctly rounded like sqrtsd).
inline double root(double x) { return __builtin_sqrt(x); }
template <class V>
V root_by_lanes(V x) {
  V r;
  for (int l = 0; l < static_cast<int>(sizeof(V) / sizeof(double)); ++l) r[l] = __builtin_sqrt(x[l]);
  return r;
}
inline Vectors<2>::V root(Vectors<2>::V x) {
#if defined(__SSE2__)
  return reinterpret_cast<Vectors<2>::V>(_mm_sqrt_pd(reinterpret_cast<__m128d>(x)));
#else
  return root_by_lanes(x);
#endif
}
#if defined(__AVX__)  // only in the 4-wide kernel's file (a 32-byte vector needs AVX to be passed in registers)
inline Vectors<4>::V root(Vectors<4>::V x) {
  return reinterpret_cast<Vectors<4>::V>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(x)));
}
#endif

template <int W>
struct Phase {
  using V = typename Vectors<W>::V;
  using M = decltype(V{} < V{});
  template <class T>
  using Mask = decltype(T{} < T{});

  static double splat(double x, double) { return x; }
  static V splat(double x, V) { return V{} + x; }
  static double load(const double* p, double) { return *p; }
  static V load(const double* p, V) {
    V v;
    __builtin_memcpy(&v, p, sizeof v);
    return v;
  }
  static void store(double* p, double x) { *p = x; }
  static void store(double* p, V x) { __builtin_memcpy(p, &x, sizeof x); }
  static bool all(M m) {
    bool a = true;
    for (int l = 0; l < W; ++l) a = a && m[l] != 0;
    return a;
  }
  static int count(bool m) { return m ? 1 : 0; }
  static int count(M m) {
    int c = 0;
    for (int l = 0; l < W; ++l) c += m[l] != 0 ? 1 : 0;
    return c;
  }
  static bool both(bool a, bool b) { return a && b; }
  static M both(M a, M b) { return a & b; }
  // std::clamp(u, lo, hi): (u < lo) ? lo : (hi < u) ? hi : u.
  static double clamp(double u, double lo, double hi) { return (u < lo) ? lo : (hi < u) ? hi : u; }
  static V clamp(V u, double lo, double hi) {
    const V vlo = splat(lo, V{}), vhi = splat(hi, V{});
    return u < vlo ? vlo : (vhi < u ? vhi : u);
  }

  // FlatInversion::at (motion) or held_point (a held phase) at the instants k .. k + (W or 1), stored as
  // compute_by_instants stores them; the mask says where it is feasible.
  template <class T, bool mid, bool motion>
  static Mask<T> evaluate(const Constants& c, const Held* held, const Columns& col, int k, Out* out) {
    const T a = load(col.a + k, T{}), a_dot = load(col.a_dot + k, T{});
    T x1, x3, x3_dot{};
    Mask<T> ok;
    if constexpr (motion) {
      // FlatInversion::reference and at().
      const T s0 = load(col.s0 + k, T{}), s1 = load(col.s1 + k, T{}), s2 = load(col.s2 + k, T{});
      x1 = c.th8 + c.span * s0;
      const T x1d = c.span * s1, x1dd = c.span * s2;
      const T q = -c.th1 * x1 - c.th2 * x1d - c.th3 - x1dd;
      const T X = root(2.0 * q / c.th4);
      x3 = a * X;
      if (mid || c.eddy) {
        const T x1ddd = c.span * load(col.s3 + k, T{});
        const T q_dot = -c.th1 * x1d - c.th2 * x1dd - x1ddd;
        x3_dot = a_dot * X + a * q_dot / (c.th4 * X);
      }
      ok = both(q > 0.0, x3 < c.th6);
    } else {
      x1 = splat(held->x1, T{});
      x3 = a * held->X;
      if (mid || c.eddy) x3_dot = a_dot * held->X + a * held->rate;
      ok = x3 < c.th6;
    }
    T y2 = x3 * (x1 + c.th5 / (1.0 - x3 / c.th6));
    if (c.eddy) y2 += c.th10 * x3_dot;
    if (!mid) {
      store(out->y1_hat + k, x1);
      store(out->y2_hat + k, y2);
      store(out->x3_ref + k, x3);
    } else {
      const T u_ff = x3_dot + c.th7 * y2;
      const T u = clamp(u_ff, c.u_min, c.u_max);
      store(out->u_ff + k, u_ff);
      store(out->u + k, u);
      out->clipped += count(u != u_ff);
    }
    return ok;
  }

  // evaluate() over the instants [begin, end) of one phase; false where any is infeasible.
  template <bool mid, bool motion>
  static bool run(const Constants& c, const Held* held, const Columns& col, int begin, int end, Out* out) {
    if (!motion && !held->ok && begin < end) return false;
    M ok = V{} == V{};
    int k = begin;
    for (; k + W <= end; k += W) ok &= evaluate<V, mid, motion>(c, held, col, k, out);
    bool tail = true;
    for (; k < end; ++k) tail = evaluate<double, mid, motion>(c, held, col, k, out) && tail;
    return all(ok) && tail;
  }

  static bool phase(const Constants& c, const Held* held, const Columns& col, int begin, int end, bool mid,
                    Out* out) {
    if (held == nullptr)
      return mid ? run<true, true>(c, held, col, begin, end, out) : run<false, true>(c, held, col, begin, end, out);
    return mid ? run<true, false>(c, held, col, begin, end, out) : run<false, false>(c, held, col, begin, end, out);
  }
};

}  // namespace
}  // namespace r2r::inversion
