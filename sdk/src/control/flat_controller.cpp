#include "r2r/control/flat_controller.hpp"

#include <algorithm>

namespace r2r {

void Profile::resize(int n) {
  const auto s = static_cast<std::size_t>(n);
  u.resize(s);
  u_ff.resize(s);
  y1_hat.resize(s);
  y2_hat.resize(s);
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

}  // namespace

Feasibility FlatController::compute(const Theta& th, Profile* out) const {
  if (Feasibility f = check_theta(th); !f.ok()) return f;
  const Timeline& tl = timeline();
  const int n = tl.samples();
  if (out->size() != n) out->resize(n);
  out->clipped = 0;
  std::string why;
  FlatPoint p;
  for (int k = 0; k < n; ++k) {
    const double tk = tl.t(k);
    // ŷ at the sampling instant; u at mid-interval, which cancels the half-sample delay of the hold (§5).
    if (!inv_.at(th, tk, &p, &why)) return infeasible(k, tk, p.phase, why);
    out->y1_hat[static_cast<std::size_t>(k)] = p.x1;
    out->y2_hat[static_cast<std::size_t>(k)] = p.y2;
    const double tm = tk + 0.5 * tl.dt();
    if (!inv_.at(th, tm, &p, &why)) return infeasible(k, tm, p.phase, why);
    const double u = std::clamp(p.u, supply_.u_min, supply_.u_max);
    out->u_ff[static_cast<std::size_t>(k)] = p.u;
    out->u[static_cast<std::size_t>(k)] = u;
    if (u != p.u) ++out->clipped;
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
    const double tk = tl.t(k);
    if (!inv_.gradient(th, tk, &g, &why)) return infeasible(k, tk, inv_.reference(th, tk).phase, why);
    for (int j = 0; j < Theta::kSize; ++j) (*dy2)(k, j) = g[static_cast<std::size_t>(j)];
  }
  return {};
}

}  // namespace r2r
