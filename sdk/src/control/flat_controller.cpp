#include "r2r/control/flat_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "inversion_phase.hpp"
#include "r2r/plant/relay_batch.hpp"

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

// The vector evaluation of the phases (inversion_kernel.hpp) in the width asked for.
inversion::PhaseKernel phase_kernel(int vector_width) {
  if (vector_width == 2) return inversion::phase_sse2;
#ifdef R2R_INVERSION_AVX2
  if (vector_width == 4 && RelayBatch::available(RelayBatch::Simd::avx2)) return inversion::phase_avx2;
#endif
  throw std::invalid_argument("FlatController: no vector width " + std::to_string(vector_width) +
                              " on this CPU (or build)");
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
  static const int width = RelayBatch::simd() == RelayBatch::Simd::avx2 ? 4 : 2;
  return compute(th, out, width);
}

Feasibility FlatController::compute(const Theta& th, Profile* out, int vector_width) const {
  const inversion::PhaseKernel phase = phase_kernel(vector_width);
  if (Feasibility f = check_theta(th); !f.ok()) return f;
  const int n = timeline().samples();
  if (out->size() != n) out->resize(n);
  const inversion::Constants c{th(1), th(2), th(3), th(4), th(5), th(6), th(7), th(8), th(Theta::kEddy),
                               th(9) - th(8), th(Theta::kEddy) != 0.0, supply_.u_min, supply_.u_max};
  const HeldBalance open_b = held_balance(th, th(8)), closed_b = held_balance(th, th(9));
  const inversion::Held open{open_b.ok, open_b.x1, open_b.X, open_b.rate};
  const inversion::Held closed{closed_b.ok, closed_b.x1, closed_b.X, closed_b.rate};
  const ShapeColumns& sc = sample_columns_;
  const ShapeColumns& mc = mid_columns_;
  const inversion::Columns at_t{sc.s0.data(), sc.s1.data(), sc.s2.data(), sc.s3.data(), sc.a.data(), sc.a_dot.data()};
  const inversion::Columns at_mid{mc.s0.data(), mc.s1.data(), mc.s2.data(), mc.s3.data(), mc.a.data(), mc.a_dot.data()};
  inversion::Out o{out->y1_hat.data(), out->y2_hat.data(), out->x3_ref.data(), out->u_ff.data(), out->u.data(), 0};
  const bool feasible = phase(c, &open, at_t, 0, sc.motion, false, &o) &&
                        phase(c, nullptr, at_t, sc.motion, sc.hold, false, &o) &&
                        phase(c, &closed, at_t, sc.hold, n, false, &o) &&
                        phase(c, &open, at_mid, 0, mc.motion, true, &o) &&
                        phase(c, nullptr, at_mid, mc.motion, mc.hold, true, &o) &&
                        phase(c, &closed, at_mid, mc.hold, n, true, &o);
  out->clipped = o.clipped;
  if (feasible) return {};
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
