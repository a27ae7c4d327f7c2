// A strategy running OnlineNelderMead on x = θ̂/θ_nom (case study §7); the cost is the derived class's.
// nelder_mead (J_IM) and r2r_dm (J_DM) are this class with a different cost(): R2R-IM and R2R-DM differ only
// in the cost.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "adapted_space.hpp"
#include "nelder_mead_state.hpp"
#include "online_nelder_mead.hpp"
#include "r2r/adapt/cost.hpp"
#include "r2r/sdk/options.hpp"
#include "r2r/sdk/strategy.hpp"
#include "state_codec.hpp"

namespace r2r::plugins {

// The options every Nelder–Mead strategy reads (docs/plugin-guide.md lists them).
inline OnlineNelderMead::Options read_nelder_mead_options(sdk::OptionReader& opts) {
  OnlineNelderMead::Options o;
  o.tol_x = opts.number("tol_x", o.tol_x);
  opts.check(std::isfinite(o.tol_x) && o.tol_x >= 0.0, "tol_x", "must be a number >= 0");
  return o;
}

class NelderMeadStrategy : public sdk::Strategy {
 public:
  void ask(sdk::ThetaOut theta) override { space_.to_theta(nm_.ask(), theta); }

  void tell(const sdk::Observation& obs) override {
    if (!space_.same_point(nm_.ask(), obs.theta_asked))
      throw sdk::Error(R2R_ERR_PROTOCOL, id_ + ": the observation's theta_asked is not the point this strategy "
                                               "asked (a tell for another ask, or a state restored out of step)");
    nm_.tell(cost_of_asked(obs));
  }

  double best(sdk::ThetaOut theta) override {
    space_.to_theta(nm_.best(), theta);
    return nm_.best_cost();
  }

  std::string save_state() override {
    StateWriter w(id_, kFormat, fingerprint_);
    write_nelder_mead(w, "", nm_);
    return w.finish();
  }

  void load_state(std::string_view bytes) override {
    StateReader r(bytes, id_, kFormat, fingerprint_);
    OnlineNelderMead restored = nm_;  // a state that fails part-way leaves the strategy as it was
    read_nelder_mead(r, "", &restored);
    r.finish();
    nm_ = restored;
  }

 protected:
  // `options_fingerprint` covers the derived class's options, so that a state saved under other options is
  // refused rather than silently continued with different rules.
  NelderMeadStrategy(const sdk::Problem& problem, std::string id, OnlineNelderMead::Options options,
                     Fnv1a options_fingerprint)
      : id_(std::move(id)),
        space_(problem, id_),
        nm_(space_.ones(), problem.initial_step, options),
        fingerprint_(fingerprint(space_, options, options_fingerprint)) {}

  // The cost of the operation from its data (the asked point was used: no fallback, no forced cost).
  virtual double cost(const sdk::Observation& obs) const = 0;

  const std::string& id() const { return id_; }

 private:
  static constexpr int kFormat = 1;

  // §7: a failed ask (forced +∞, fallback, out of bounds, infeasible) is ranked worst. The data of a fallback
  // operation belong to theta_used, never to the asked point; an out-of-bounds ask is +∞ even if the host did
  // not flag it, so that the strategy behaves the same with any host.
  double cost_of_asked(const sdk::Observation& obs) const {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    if (obs.cost_forced()) return obs.forced_cost;
    if (obs.fallback || !obs.asked_feasible || !obs.asked_in_bounds || !space_.in_bounds(nm_.ask())) return kInf;
    return cost(obs);
  }

  static std::uint64_t fingerprint(const AdaptedSpace& space, const OnlineNelderMead::Options& o, Fnv1a extra) {
    Fnv1a h = space.fingerprint();
    h.number(o.reflection).number(o.expansion).number(o.contraction).number(o.shrink).number(o.tol_x);
    h.integer(static_cast<std::int64_t>(extra.value()));
    return h.value();
  }

  std::string id_;
  AdaptedSpace space_;
  OnlineNelderMead nm_;
  std::uint64_t fingerprint_;
};

// J_IM of an observation (§6), checked: an observation without samples cannot be costed.
inline double im_cost_of(const sdk::Observation& obs, const std::string& id) {
  if (obs.i.empty())
    throw sdk::Error(R2R_ERR_INVALID_ARGUMENT, id + ": the observation has no current samples and no forced cost");
  if (!(std::isfinite(obs.f_s) && obs.f_s > 0.0))
    throw sdk::Error(R2R_ERR_INVALID_ARGUMENT, id + ": the observation's f_s is not a positive sample rate");
  return cost_im(obs.i.data(), obs.y2_hat.data(), obs.i.size(), obs.f_s);
}

}  // namespace r2r::plugins
