// subspace: the online Nelder–Mead of §7 on J_IM, run only in the directions the cost can see
// (plugins/subspace/README.md).
//
// The basis V comes from the Fisher information of the predicted current at the current estimate
// (subspace_basis.hpp); the simplex lives in ξ with x = x_center + V ξ. Every `refresh_every` operations the basis
// is recomputed at the best point told and the simplex restarts there (ξ = 0) with the initial step. Directions
// the prediction cannot see (θ2, whose column is ~1e-12 of the largest, and under `stops` the scaling that leaves
// ŷ2 unchanged) are then not searched: every operation is spent where J can change.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "../common/adapted_space.hpp"
#include "../common/nelder_mead_state.hpp"
#include "../common/nelder_mead_strategy.hpp"  // im_cost_of, read_nelder_mead_options
#include "../common/online_nelder_mead.hpp"
#include "../common/state_codec.hpp"
#include "r2r/sdk/options.hpp"
#include "r2r/sdk/strategy.hpp"
#include "subspace_basis.hpp"

namespace {

using r2r::plugins::AdaptedSpace;
using r2r::plugins::Basis;
using r2r::plugins::BasisRule;
using r2r::plugins::Fnv1a;
using r2r::plugins::OnlineNelderMead;
using r2r::plugins::StateReader;
using r2r::plugins::StateWriter;

constexpr const char* kId = "subspace";
constexpr int kFormat = 1;
constexpr double kInf = std::numeric_limits<double>::infinity();
// The smallest restart step along a direction, relative to the initial step: a collapsed simplex restarts small
// but not degenerate (its expansions can still grow it by 2 per iteration).
constexpr double kMinRestartStep = 1e-4;

struct SubspaceOptions {
  BasisRule rule;
  std::int64_t refresh_every = 100;
  OnlineNelderMead::Options nelder_mead;

  Fnv1a fingerprint() const {
    Fnv1a h;
    h.integer(static_cast<int>(rule.kind)).number(rule.threshold).integer(static_cast<std::int64_t>(rule.count));
    h.integer(static_cast<int>(rule.sensitivity));
    h.integer(refresh_every).number(nelder_mead.tol_x);
    return h;
  }
};

SubspaceOptions read_options(const std::string& yaml) {
  r2r::sdk::OptionReader opts(kId, yaml);
  SubspaceOptions o;
  const bool by_count = opts.choice("rule", "relative", {"relative", "count"}) == "count";
  o.rule.kind = by_count ? BasisRule::Kind::count : BasisRule::Kind::relative;
  // Each rule has its own parameter; giving the other one is a mistake worth reporting.
  const double threshold = opts.number("threshold", -1.0);
  const std::int64_t count = opts.integer("count", -1);
  opts.check(!(by_count && threshold != -1.0), "threshold", "applies to rule: relative only");
  opts.check(!(!by_count && count != -1), "count", "applies to rule: count only");
  if (threshold != -1.0) {
    opts.check(std::isfinite(threshold) && threshold > 0.0 && threshold <= 1.0, "threshold", "must be in (0, 1]");
    o.rule.threshold = threshold;
  }
  if (count != -1) {
    opts.check(count >= 1 && count <= r2r::Theta::kSize, "count", "must be an integer in 1..9");
    o.rule.count = static_cast<std::size_t>(count);
  }
  o.rule.sensitivity = opts.choice("sensitivity", "residual", {"residual", "prediction"}) == "prediction"
                           ? BasisRule::Sensitivity::prediction
                           : BasisRule::Sensitivity::residual;
  o.refresh_every = opts.integer("refresh_every", o.refresh_every);
  opts.check(o.refresh_every >= 1 && o.refresh_every <= 1000000, "refresh_every", "must be an integer in 1..1000000");
  o.nelder_mead = r2r::plugins::read_nelder_mead_options(opts);
  opts.finish();
  return o;
}

r2r::Timeline timeline_of(const r2r::sdk::Problem& p) {
  const r2r::sdk::Geometry& g = p.geometry;
  return r2r::Timeline{g.t_p, g.T, g.t_f, g.f_s, g.margin, g.margin_ramp};
}

class SubspaceStrategy final : public r2r::sdk::Strategy {
 public:
  explicit SubspaceStrategy(const r2r::sdk::Problem& problem)
      : options_(read_options(problem.options_yaml)),
        space_(problem, kId),
        timeline_(timeline_of(problem)),
        supply_{problem.geometry.u_min, problem.geometry.u_max},
        initial_step_(problem.initial_step),
        R_hat_(problem.theta_nominal[6]),
        fingerprint_(fingerprint()),
        center_(space_.start()),
        basis_(basis_at(center_)),
        nm_(std::vector<double>(basis_.r, 0.0), initial_step_, options_.nelder_mead),
        best_(space_.start()) {}

  void ask(r2r::sdk::ThetaOut theta) override { space_.to_theta(point_of(nm_.ask()), theta); }

  void tell(const r2r::sdk::Observation& obs) override {
    const std::vector<double> asked = point_of(nm_.ask());
    if (!space_.same_point(asked, obs.theta_asked))
      throw r2r::sdk::Error(R2R_ERR_PROTOCOL, std::string(kId) + ": the observation's theta_asked is not the point "
                                                                  "this strategy asked");
    // §7: a failed ask is +∞, and so is an out-of-bounds one even if the host did not flag it; the data of a
    // fallback belong to theta_used, never to the asked point.
    double J = kInf;
    if (obs.cost_forced())
      J = obs.forced_cost;
    else if (!obs.fallback && obs.asked_feasible && obs.asked_in_bounds && space_.in_bounds(asked))
      J = r2r::plugins::im_cost_of(obs, kId);
    const double ranked = std::isfinite(J) ? J : kInf;
    if (ranked < best_cost_) {  // strict: a tie keeps the older best
      best_ = asked;
      best_cost_ = ranked;
    }
    nm_.tell(J);
    if (std::isfinite(obs.R_hat) && obs.R_hat > 0.0) R_hat_ = obs.R_hat;
    if (++since_refresh_ >= options_.refresh_every) refresh();
  }

  double best(r2r::sdk::ThetaOut theta) override {
    space_.to_theta(best_, theta);
    return best_cost_;
  }

  std::string save_state() override {
    StateWriter w(kId, kFormat, fingerprint_);
    w.numbers("center", center_);
    w.integer("rank", static_cast<std::int64_t>(basis_.r));
    w.numbers("basis", basis_.V);
    w.integer("since_refresh", since_refresh_);
    w.number("R_hat", R_hat_);
    w.numbers("best", best_);
    w.number("best_cost", best_cost_);
    r2r::plugins::write_nelder_mead(w, "nm_", nm_);
    return w.finish();
  }

  void load_state(std::string_view bytes) override {
    StateReader r(bytes, kId, kFormat, fingerprint_);
    const std::size_t n = space_.dimension();
    std::vector<double> center = r.numbers("center", n);
    const std::int64_t rank = r.integer("rank");
    if (rank < 1 || rank > static_cast<std::int64_t>(n)) r.fail("rank " + std::to_string(rank) + " out of 1..n");
    Basis basis;
    basis.n = n;
    basis.r = static_cast<std::size_t>(rank);
    basis.V = r.numbers("basis", n * basis.r);
    const std::int64_t since = r.integer("since_refresh");
    if (since < 0 || since >= options_.refresh_every) r.fail("operations since the refresh out of range");
    const double R_hat = r.number("R_hat");
    if (!(std::isfinite(R_hat) && R_hat > 0.0)) r.fail("R_hat is not a positive resistance");
    std::vector<double> best = r.numbers("best", n);
    const double best_cost = r.number("best_cost");
    OnlineNelderMead nm(std::vector<double>(basis.r, 0.0), initial_step_, options_.nelder_mead);
    r2r::plugins::read_nelder_mead(r, "nm_", &nm);
    r.finish();
    for (const std::vector<double>* v : {&center, &basis.V, &best})
      for (double x : *v)
        if (!std::isfinite(x)) r.fail("non-finite center, basis or best point");

    center_ = std::move(center);
    basis_ = std::move(basis);
    since_refresh_ = since;
    R_hat_ = R_hat;
    best_ = std::move(best);
    best_cost_ = best_cost;
    nm_ = std::move(nm);
  }

 private:
  // x = x_center + V ξ.
  std::vector<double> point_of(const std::vector<double>& xi) const {
    std::vector<double> x = center_;
    for (std::size_t c = 0; c < basis_.r; ++c)
      for (std::size_t k = 0; k < basis_.n; ++k) x[k] += basis_.V[c * basis_.n + k] * xi[c];
    return x;
  }

  Basis basis_at(const std::vector<double>& x) const {
    double theta[r2r::Theta::kSize];
    space_.to_theta(x, r2r::sdk::ThetaOut(theta, r2r::Theta::kSize));
    r2r::plugins::BasisPoint at;
    for (int j = 1; j <= r2r::Theta::kSize; ++j) {
      at.theta(j) = theta[j - 1];
      at.scale(j) = space_.problem().scale(j);
    }
    at.theta(7) = R_hat_;  // the model device's coil resistance (ŷ2 does not depend on it)
    at.timeline = timeline_;
    at.supply = supply_;
    at.z_min = space_.problem().geometry.z_min;
    at.z_max = space_.problem().geometry.z_max;
    return r2r::plugins::sensitivity_basis(at, space_.problem().adapted, options_.rule);
  }

  // A new basis at the best point told, and a fresh simplex there. Its step along each new direction is the
  // extent of the old simplex along it (at most the initial step, at least kMinRestartStep of it): restarting at
  // the initial step would throw away what the search has narrowed down, and one common step would send the
  // first new vertices far out along the stiff directions (a spike of J at every refresh).
  void refresh() {
    since_refresh_ = 0;
    std::vector<std::vector<double>> vertices;
    for (std::size_t k = 0; k <= nm_.dimension(); ++k) vertices.push_back(point_of(nm_.vertex(k)));
    if (std::isfinite(best_cost_)) center_ = best_;
    basis_ = basis_at(center_);
    std::vector<double> steps(basis_.r, 0.0);
    for (std::size_t c = 0; c < basis_.r; ++c) {
      for (const std::vector<double>& x : vertices) {
        double along = 0.0;
        for (std::size_t k = 0; k < basis_.n; ++k) along += basis_.V[c * basis_.n + k] * (x[k] - center_[k]);
        steps[c] = std::max(steps[c], std::abs(along));
      }
      steps[c] = std::clamp(steps[c], kMinRestartStep * initial_step_, initial_step_);
    }
    nm_ = OnlineNelderMead(std::vector<double>(basis_.r, 0.0), steps, options_.nelder_mead);
  }

  std::uint64_t fingerprint() const {
    Fnv1a h = space_.fingerprint();
    h.integer(static_cast<std::int64_t>(options_.fingerprint().value()));
    const r2r::Timeline& t = timeline_;
    h.number(t.t_p).number(t.T).number(t.t_f).number(t.f_s).number(t.margin).number(t.margin_ramp);
    h.number(supply_.u_min).number(supply_.u_max);
    return h.value();
  }

  SubspaceOptions options_;
  AdaptedSpace space_;
  r2r::Timeline timeline_;
  r2r::SupplyLimits supply_;
  double initial_step_;
  double R_hat_;                   // the last R̂ told (θ_nom,7 before any): the model device's resistance
  std::uint64_t fingerprint_;

  std::vector<double> center_;     // x_center
  Basis basis_;                    // V: n × r
  OnlineNelderMead nm_;            // on ξ
  std::int64_t since_refresh_ = 0;
  std::vector<double> best_;       // in x
  double best_cost_ = kInf;
};

}  // namespace

R2R_EXPORT_STRATEGY(SubspaceStrategy, "subspace", "1.0.0")
