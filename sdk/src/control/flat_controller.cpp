#include "r2r/control/flat_controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace r2r {

void Profile::resize(int n) {
  const auto s = static_cast<std::size_t>(n);
  u.resize(s);
  u_ff.resize(s);
  y1_hat.resize(s);
  y2_hat.resize(s);
  x3_ref.resize(s);
}

namespace {

Feasibility infeasible(int k, double t, Phase phase, std::string why) {
  Feasibility f;
  f.feasible = false;
  f.sample = k;
  f.t = t;
  f.reason = std::string("sample ") + std::to_string(k) + " (" + to_string(phase) + "): " + why;
  return f;
}

// In a held phase x1 is a stop coordinate and ẋ1 = ẍ1 = x1⁽³⁾ = 0, so the force balance q, its rate q̇ (a signed
// zero) and X = sqrt(2q/θ4) are the same at every sample of the phase, yet FlatInversion::at recomputes them (a
// square root and two divisions) at each of the ~700 held evaluations of a profile. They are computed here once
// per phase with at()'s own expressions, so the profile is bit-identical; wherever at() would fail the sample is
// handed to at() itself, which produces the message.
struct HeldBalance {
  bool ok = false;       // q > 0
  double x1 = 0.0;       // the stop coordinate, H⁻¹
  double X = 0.0;        // sqrt(2q/θ4), Wb
  double rate = 0.0;     // q̇/(θ4 X): ±0, so that a·rate equals at()'s a·q̇/(θ4 X) bit for bit
};

HeldBalance held_balance(const Theta& th, double x1) {
  HeldBalance b;
  b.x1 = x1;
  const double q = -th(1) * x1 - th(2) * 0.0 - th(3) - 0.0;  // balance() with ẋ1 = ẍ1 = 0
  if (!(q > 0.0)) return b;
  const double q_dot = -th(1) * 0.0 - th(2) * 0.0 - 0.0;      // −θ1 ẋ1 − θ2 ẍ1 − x1⁽³⁾
  b.X = std::sqrt(2.0 * q / th(4));
  b.rate = q_dot / (th(4) * b.X);
  b.ok = true;
  return b;
}

// FlatInversion::at for a held phase; false where at() would fail.
bool held_point(const Theta& th, const HeldBalance& b, const FlatInversion::Shape& sh, double* y2, double* u,
                double* x3_out) {
  if (!b.ok) return false;
  const double x3 = sh.a * b.X;
  const double x3_dot = sh.a_dot * b.X + sh.a * b.rate;
  if (!(x3 < th(6))) return false;
  *y2 = x3 * (b.x1 + th(5) / (1.0 - x3 / th(6)));
  if (th(Theta::kEddy) != 0.0) *y2 += th(Theta::kEddy) * x3_dot;  // extended model, as in at()
  *u = x3_dot + th(7) * *y2;
  *x3_out = x3;
  return true;
}

// The vector evaluation. Within one θ̂ the instants of a phase are independent, so W of them are evaluated at
// once with GCC's vector extensions (also Clang's): each operator is the elementwise IEEE operation, so the
// expressions of at() and held_point() written in their order give their bits in every lane (the sources are
// compiled with -ffp-contract=off; sqrtpd is correctly rounded like sqrtsd). Two doubles: the SSE2 register of the
// x86-64 baseline; the iterations are independent, so the core overlaps the division chains of several vectors.
// The functions are templates over T = double (a phase's last odd instant) and V.
constexpr int W = 2;  // splat() fills two
using V = double __attribute__((vector_size(W * sizeof(double))));
using M = decltype(V{} < V{});

inline double splat(double x, double) { return x; }
inline V splat(double x, V) { return V{x, x}; }
inline double load(const double* p, double) { return *p; }
inline V load(const double* p, V) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(double* p, double x) { *p = x; }
inline void store(double* p, V x) { std::memcpy(p, &x, sizeof x); }
inline double root(double x) { return std::sqrt(x); }
inline V root(V x) {
#if defined(__SSE2__)
  return reinterpret_cast<V>(_mm_sqrt_pd(reinterpret_cast<__m128d>(x)));
#else
  V r;
  for (int l = 0; l < W; ++l) r[l] = std::sqrt(x[l]);
  return r;
#endif
}
inline bool all(M m) {
  bool a = true;
  for (int l = 0; l < W; ++l) a = a && m[l] != 0;
  return a;
}
inline int count(bool m) { return m ? 1 : 0; }
inline int count(M m) {
  int c = 0;
  for (int l = 0; l < W; ++l) c += m[l] != 0 ? 1 : 0;
  return c;
}
inline bool both(bool a, bool b) { return a && b; }
inline M both(M a, M b) { return a & b; }
// std::clamp(u, lo, hi): (u < lo) ? lo : (hi < u) ? hi : u.
inline double clamp(double u, double lo, double hi) { return std::clamp(u, lo, hi); }
inline V clamp(V u, double lo, double hi) {
  const V vlo = splat(lo, V{}), vhi = splat(hi, V{});
  return u < vlo ? vlo : (vhi < u ? vhi : u);
}
template <class T>
using Mask = decltype(T{} < T{});

// What one θ̂ gives every instant of a phase.
struct Constants {
  double th1, th2, th3, th4, th5, th6, th7, th8, th10, span;  // span = θ9 − θ8 (FlatInversion::reference)
  bool eddy;                                                  // θ10 ≠ 0
  double u_min, u_max;
};

enum class Instant { sample, mid };  // ŷ1, ŷ2, x3 at t_k; u_ff and u at t_k + 1/(2 f_s)

// FlatInversion::at (motion) or held_point (a held phase of balance `held`) at the instants k .. k + (W or 1),
// stored into `out` as compute_by_instants stores them; the mask says where it is feasible.
template <class T, Instant what, bool motion>
Mask<T> evaluate(const Constants& c, const HeldBalance* held, const std::vector<double>* const col[6], std::size_t k,
                 Profile* out) {
  const T a = load(&(*col[4])[k], T{}), a_dot = load(&(*col[5])[k], T{});
  T x1, x3, x3_dot{};
  Mask<T> ok;
  if constexpr (motion) {
    // FlatInversion::reference and at().
    const T s0 = load(&(*col[0])[k], T{}), s1 = load(&(*col[1])[k], T{}), s2 = load(&(*col[2])[k], T{});
    x1 = c.th8 + c.span * s0;
    const T x1d = c.span * s1, x1dd = c.span * s2;
    const T q = -c.th1 * x1 - c.th2 * x1d - c.th3 - x1dd;
    const T X = root(2.0 * q / c.th4);
    x3 = a * X;
    if (what == Instant::mid || c.eddy) {
      const T x1ddd = c.span * load(&(*col[3])[k], T{});
      const T q_dot = -c.th1 * x1d - c.th2 * x1dd - x1ddd;
      x3_dot = a_dot * X + a * q_dot / (c.th4 * X);
    }
    ok = both(q > 0.0, x3 < c.th6);
  } else {
    x1 = splat(held->x1, T{});
    x3 = a * held->X;
    if (what == Instant::mid || c.eddy) x3_dot = a_dot * held->X + a * held->rate;
    ok = x3 < c.th6;
  }
  T y2 = x3 * (x1 + c.th5 / (1.0 - x3 / c.th6));
  if (c.eddy) y2 += c.th10 * x3_dot;
  if (what == Instant::sample) {
    store(&out->y1_hat[k], x1);
    store(&out->y2_hat[k], y2);
    store(&out->x3_ref[k], x3);
  } else {
    const T u_ff = x3_dot + c.th7 * y2;
    const T u = clamp(u_ff, c.u_min, c.u_max);
    store(&out->u_ff[k], u_ff);
    store(&out->u[k], u);
    out->clipped += count(u != u_ff);
  }
  return ok;
}

// evaluate() over the instants [begin, end) of one phase (motion, or held with balance `held`); false where any
// is infeasible.
template <Instant what, bool motion>
bool evaluate_phase(const Constants& c, const HeldBalance* held, const std::vector<double>* const col[6], int begin,
                    int end, Profile* out) {
  if (!motion && !held->ok && begin < end) return false;
  M ok = V{} == V{};
  auto k = static_cast<std::size_t>(begin);
  const auto e = static_cast<std::size_t>(end);
  for (; k + W <= e; k += W) ok &= evaluate<V, what, motion>(c, held, col, k, out);
  bool tail = true;
  for (; k < e; ++k) tail = evaluate<double, what, motion>(c, held, col, k, out) && tail;
  return all(ok) && tail;
}

}  // namespace

FlatController::FlatController(const Timeline& timeline, const SupplyLimits& supply)
    : inv_(timeline), supply_(supply) {
  const int n = timeline.samples();
  at_sample_.reserve(static_cast<std::size_t>(n));
  at_mid_.reserve(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    at_sample_.push_back(inv_.shape(timeline.t(k)));
    // u at mid-interval cancels the half-sample delay of the hold (§5).
    at_mid_.push_back(inv_.shape(timeline.t(k) + 0.5 * timeline.dt()));
  }
  auto columns = [](const std::vector<FlatInversion::Shape>& shapes, ShapeColumns* c) {
    auto in = [&](Phase ph) {
      return static_cast<int>(std::count_if(shapes.begin(), shapes.end(), [ph](const auto& sh) { return sh.phase == ph; }));
    };
    c->motion = in(Phase::pre_flux);
    c->hold = c->motion + in(Phase::motion);
    for (const FlatInversion::Shape& sh : shapes) {
      c->s0.push_back(sh.s0), c->s1.push_back(sh.s1), c->s2.push_back(sh.s2), c->s3.push_back(sh.s3);
      c->a.push_back(sh.a), c->a_dot.push_back(sh.a_dot);
    }
  };
  columns(at_sample_, &sample_columns_);
  columns(at_mid_, &mid_columns_);
  // shape() decides the phase by t against t_p and t_ref, so along the increasing instants the phases come in this
  // order; compute() relies on it.
  for (int k = 0; k < n; ++k)
    for (const auto& [shapes, c] : {std::pair{&at_sample_, &sample_columns_}, std::pair{&at_mid_, &mid_columns_}}) {
      const Phase expected = k < c->motion ? Phase::pre_flux : k < c->hold ? Phase::motion : Phase::hold;
      if ((*shapes)[static_cast<std::size_t>(k)].phase != expected)
        throw std::logic_error("FlatController: the phases of the timeline are not in the order pre-flux, motion, hold");
    }
}

Feasibility FlatController::compute(const Theta& th, Profile* out) const {
  if (Feasibility f = check_theta(th); !f.ok()) return f;
  const int n = timeline().samples();
  if (out->size() != n) out->resize(n);
  out->clipped = 0;
  const Constants c{th(1), th(2), th(3), th(4), th(5), th(6), th(7), th(8), th(Theta::kEddy), th(9) - th(8),
                    th(Theta::kEddy) != 0.0, supply_.u_min, supply_.u_max};
  const HeldBalance open = held_balance(th, th(8)), closed = held_balance(th, th(9));
  const ShapeColumns& sc = sample_columns_;
  const ShapeColumns& mc = mid_columns_;
  const std::vector<double>* const at_t[6] = {&sc.s0, &sc.s1, &sc.s2, &sc.s3, &sc.a, &sc.a_dot};
  const std::vector<double>* const at_mid[6] = {&mc.s0, &mc.s1, &mc.s2, &mc.s3, &mc.a, &mc.a_dot};
  if (evaluate_phase<Instant::sample, false>(c, &open, at_t, 0, sc.motion, out) &&
      evaluate_phase<Instant::sample, true>(c, nullptr, at_t, sc.motion, sc.hold, out) &&
      evaluate_phase<Instant::sample, false>(c, &closed, at_t, sc.hold, n, out) &&
      evaluate_phase<Instant::mid, false>(c, &open, at_mid, 0, mc.motion, out) &&
      evaluate_phase<Instant::mid, true>(c, nullptr, at_mid, mc.motion, mc.hold, out) &&
      evaluate_phase<Instant::mid, false>(c, &closed, at_mid, mc.hold, n, out))
    return {};
  // Infeasible at some instant: find the first and say why.
  return compute_by_instants(th, out);
}

Feasibility FlatController::compute_by_instants(const Theta& th, Profile* out) const {
  if (Feasibility f = check_theta(th); !f.ok()) return f;
  const Timeline& tl = timeline();
  const int n = tl.samples();
  if (out->size() != n) out->resize(n);
  out->clipped = 0;
  std::string why;
  FlatPoint p;
  const HeldBalance open = held_balance(th, th(8)), closed = held_balance(th, th(9));
  // x1, ŷ2, u_ff and x3 at one instant: the held phases from their balance, the motion (and every failure) by at().
  auto point = [&](const FlatInversion::Shape& sh, double* x1, double* y2, double* u, double* x3) {
    if (sh.phase != Phase::motion) {
      const HeldBalance& b = sh.phase == Phase::pre_flux ? open : closed;
      if (held_point(th, b, sh, y2, u, x3)) return *x1 = b.x1, true;
    }
    if (!inv_.at(th, sh, &p, &why)) return false;
    *x1 = p.x1, *y2 = p.y2, *u = p.u, *x3 = p.x3;
    return true;
  };
  for (int k = 0; k < n; ++k) {
    const auto s = static_cast<std::size_t>(k);
    // ŷ and x3 at the sampling instant t_k, u at mid-interval.
    double x1 = 0.0, y2 = 0.0, u_ff = 0.0, x3 = 0.0, unused = 0.0;
    if (!point(at_sample_[s], &x1, &y2, &unused, &x3)) return infeasible(k, tl.t(k), p.phase, why);
    out->y1_hat[s] = x1;
    out->y2_hat[s] = y2;
    out->x3_ref[s] = x3;
    if (!point(at_mid_[s], &x1, &unused, &u_ff, &unused)) return infeasible(k, tl.t(k) + 0.5 * tl.dt(), p.phase, why);
    const double u = std::clamp(u_ff, supply_.u_min, supply_.u_max);
    out->u_ff[s] = u_ff;
    out->u[s] = u;
    if (u != u_ff) ++out->clipped;
  }
  return {};
}

Feasibility FlatController::sensitivity(const Theta& th, Eigen::MatrixXd* dy2) const {
  if (Feasibility f = check_theta(th); !f.ok()) return f;
  const Timeline& tl = timeline();
  const int n = tl.samples();
  dy2->resize(n, Theta::kSize);
  std::array<double, Theta::kSize> g{};
  std::string why;
  for (int k = 0; k < n; ++k) {
    const auto s = static_cast<std::size_t>(k);
    if (!inv_.gradient(th, at_sample_[s], &g, &why)) return infeasible(k, tl.t(k), at_sample_[s].phase, why);
    for (int j = 0; j < Theta::kSize; ++j) (*dy2)(k, j) = g[static_cast<std::size_t>(j)];
  }
  return {};
}

}  // namespace r2r
