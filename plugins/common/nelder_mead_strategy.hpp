// A strategy running OnlineNelderMead on x = θ̂/θ_nom (case study §7); the cost is the derived class's.
// nelder_mead (J_IM) and r2r_dm (J_DM) are this class with a different cost(): R2R-IM and R2R-DM differ only
// in the cost.
#pragma once

#include <algorithm>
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

// Re-measuring the best vertex and recovering from a change of the device (docs/strategies.md, "Recovery").
// Everything off by default: then the law is §7's, one evaluation per operation in Lagarias' order.
//   recheck_every:  every R operations the best vertex is asked again (one extra operation); its re-measured
//                   cost replaces the recorded one (under noise a lucky low J no longer holds the simplex).
//                   A collapsed simplex re-measures its best vertex at every operation anyway.
//   restart_factor: a change: the re-measured J exceeds restart_factor · max(recorded J, J_noise). The search
//                   then re-opens around the best point: a new simplex there whose steps are restart_step
//                   times the initial ones (1: the initial size; a change of a few % needs less).
//   noise_sigma / estimate_noise: J_noise = σ²·N/f_s from a configured σ (A), or from σ estimated on the
//                   pre-flux samples of the operations told (§11 "Model adequacy"); restart_factor needs one.
struct RecoveryOptions {
  std::int64_t recheck_every = 0;  // 0: never
  double restart_factor = 0.0;     // 0: never restart
  double restart_step = 1.0;       // the re-opened simplex's steps over the initial ones, (0, 1]
  double noise_sigma = -1.0;       // A; < 0: not configured
  bool estimate_noise = false;
  double numerical_floor = 1e-12;  // A²·s: J_noise's lower bound (the integrator's in-class J, docs)
  bool on() const { return recheck_every > 0 || restart_factor > 0.0; }
  Fnv1a fingerprint() const {
    Fnv1a h;
    if (on())
      h.integer(recheck_every).number(restart_factor).number(noise_sigma).integer(estimate_noise ? 1 : 0).number(
          numerical_floor);
    if (restart_step != 1.0) h.number(restart_step);  // fingerprints of the runs before the option stay
    return h;
  }
};

inline RecoveryOptions read_recovery_options(sdk::OptionReader& opts) {
  RecoveryOptions o;
  o.recheck_every = opts.integer("recheck_every", 0);
  opts.check(o.recheck_every >= 0 && o.recheck_every <= 1000000, "recheck_every", "must be an integer in 0..1000000");
  o.restart_factor = opts.number("restart_factor", 0.0);
  opts.check(std::isfinite(o.restart_factor) && (o.restart_factor == 0.0 || o.restart_factor > 1.0), "restart_factor",
             "must be 0 (off) or > 1");
  o.restart_step = opts.number("restart_step", 1.0);
  opts.check(std::isfinite(o.restart_step) && o.restart_step > 0.0 && o.restart_step <= 1.0, "restart_step",
             "must be a number in (0, 1]");
  o.noise_sigma = opts.number("noise_sigma", -1.0);
  opts.check(std::isfinite(o.noise_sigma), "noise_sigma", "must be a number of A (>= 0)");
  o.estimate_noise = opts.boolean("estimate_noise", false);
  o.numerical_floor = opts.number("numerical_floor", o.numerical_floor);
  opts.check(std::isfinite(o.numerical_floor) && o.numerical_floor > 0.0, "numerical_floor", "must be > 0 A^2 s");
  opts.check(!(o.restart_factor > 0.0 && o.noise_sigma < 0.0 && !o.estimate_noise), "restart_factor",
             "needs a noise estimate: set noise_sigma (A, 0 for a noise-free plant) or estimate_noise: true");
  opts.check(!(o.noise_sigma >= 0.0 && o.estimate_noise), "estimate_noise",
             "conflicts with noise_sigma: give one of them");
  opts.check(!(o.restart_factor > 0.0 && o.recheck_every == 0), "restart_factor",
             "needs recheck_every > 0 (the re-measurements it compares)");
  return o;
}

// σ of the white current noise from the pre-flux samples (the held-open current is smooth there): the second
// differences hold 6σ² (r2r/adapt/adequacy.hpp does the same for the host; this copy keeps plugins header-only).
inline double preflux_sigma(const sdk::Observation& obs, double t_p) {
  const auto count = static_cast<std::size_t>(std::min<double>(static_cast<double>(obs.i.size()), t_p * obs.f_s));
  if (count < 3) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0.0;
  for (std::size_t k = 1; k + 1 < count; ++k) {
    const double d2 = obs.i[k + 1] - 2.0 * obs.i[k] + obs.i[k - 1];
    sum += d2 * d2;
  }
  return std::sqrt(sum / (6.0 * static_cast<double>(count - 2)));
}

class NelderMeadStrategy : public sdk::Strategy {
 public:
  void ask(sdk::ThetaOut theta) override { space_.to_theta(asked(), theta); }

  void tell(const sdk::Observation& obs) override {
    if (!space_.same_point(asked(), obs.theta_asked))
      throw sdk::Error(R2R_ERR_PROTOCOL, id_ + ": the observation's theta_asked is not the point this strategy "
                                               "asked (a tell for another ask, or a state restored out of step)");
    const double f = cost_of_asked(obs);
    if (!recovery_.on()) {
      nm_.tell(f);  // §7 exactly
      return;
    }
    observe_noise(obs);
    if (checking_) {
      checking_ = false;
      since_check_ = 0;
      // A failed re-measurement (a fallback, no samples) says nothing about the vertex: it keeps its cost.
      if (!changed(nm_.vertex_cost(0), f) && std::isfinite(f)) nm_.remeasured_best(f);
      return;
    }
    // A collapsed simplex asks its best vertex: every operation is a re-measurement.
    const bool collapsed = nm_.step() == OnlineNelderMead::Step::collapsed;
    const double recorded = nm_.vertex_cost(0);
    nm_.tell(f);
    if (collapsed) {
      changed(recorded, f);
      return;
    }
    // Due every R operations; deferred while a shrink (or the initial simplex) has no evaluated best vertex.
    if (recovery_.recheck_every > 0 && ++since_check_ >= recovery_.recheck_every && nm_.has_best_vertex()) {
      checking_ = true;
      check_point_ = nm_.vertex(0);
    }
  }

  // Changes detected so far (restarts of the search), for reports and tests.
  std::int64_t restarts() const { return restarts_; }

  double best(sdk::ThetaOut theta) override {
    space_.to_theta(nm_.best(), theta);
    return nm_.best_cost();
  }

  std::string save_state() override {
    StateWriter w(id_, kFormat, fingerprint_);
    write_nelder_mead(w, "", nm_);
    if (recovery_.on()) {  // absent when off: such states are those of the plain law, byte for byte
      w.integer("checking", checking_ ? 1 : 0);
      w.integer("since_check", since_check_);
      w.integer("restarts", restarts_);
      w.number("sigma_sum", sigma_sum_);
      w.integer("sigma_count", sigma_count_);
    }
    return w.finish();
  }

  void load_state(std::string_view bytes) override {
    StateReader r(bytes, id_, kFormat, fingerprint_);
    OnlineNelderMead restored = nm_;  // a state that fails part-way leaves the strategy as it was
    read_nelder_mead(r, "", &restored);
    std::int64_t checking = 0, since = 0, restarts = 0, count = 0;
    double sum = 0.0;
    if (recovery_.on()) {
      checking = r.integer("checking");
      since = r.integer("since_check");
      restarts = r.integer("restarts");
      sum = r.number("sigma_sum");
      count = r.integer("sigma_count");
      if ((checking != 0 && checking != 1) || since < 0 || restarts < 0 || count < 0 || !(sum >= 0.0))
        r.fail("inconsistent recovery state");
    }
    r.finish();
    nm_ = restored;
    checking_ = checking == 1;
    check_point_ = checking_ ? nm_.vertex(0) : std::vector<double>();
    since_check_ = since;
    restarts_ = restarts;
    sigma_sum_ = sum;
    sigma_count_ = count;
  }

 protected:
  // `options_fingerprint` covers the derived class's options, so that a state saved under other options is
  // refused rather than silently continued with different rules.
  NelderMeadStrategy(const sdk::Problem& problem, std::string id, OnlineNelderMead::Options options,
                     Fnv1a options_fingerprint, RecoveryOptions recovery = {})
      : id_(std::move(id)),
        space_(problem, id_),
        nm_(space_.start(), space_.steps(), options),
        options_(options),
        recovery_(recovery),
        t_p_(problem.geometry.t_p),
        fingerprint_(fingerprint(space_, options,
                                 recovery.on() ? options_fingerprint.integer(static_cast<std::int64_t>(
                                                     recovery.fingerprint().value()))
                                               : options_fingerprint)) {}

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

  const std::vector<double>& asked() const { return checking_ ? check_point_ : nm_.ask(); }

  void observe_noise(const sdk::Observation& obs) {
    if (!obs.i.empty() && std::isfinite(obs.f_s) && obs.f_s > 0.0) {
      samples_ = static_cast<double>(obs.i.size());
      f_s_ = obs.f_s;
    }
    if (!recovery_.estimate_noise || obs.i.empty()) return;
    const double s = preflux_sigma(obs, t_p_);
    if (std::isfinite(s)) sigma_sum_ += s, ++sigma_count_;
  }

  // J_noise = σ²·N/f_s (N = 800 samples at 100 kHz), at least the numerical floor.
  double noise_floor_J() const {
    const double sigma = recovery_.estimate_noise ? (sigma_count_ > 0 ? sigma_sum_ / static_cast<double>(sigma_count_) : 0.0)
                                                  : recovery_.noise_sigma;
    const double J = sigma * sigma * samples_ / f_s_;
    return std::isfinite(J) ? std::max(J, recovery_.numerical_floor) : recovery_.numerical_floor;
  }

  // Whether the re-measured cost f of the best vertex (recorded at `recorded`) says the device changed; if so the
  // search re-opens around the best vertex with a simplex of restart_step × the initial size. NaN never triggers.
  bool changed(double recorded, double f) {
    if (!(recovery_.restart_factor > 0.0) || !std::isfinite(f) || !std::isfinite(recorded)) return false;
    if (!(f > recovery_.restart_factor * std::max(recorded, noise_floor_J()))) return false;
    std::vector<double> steps = space_.steps();
    for (double& h : steps) h *= recovery_.restart_step;
    nm_ = OnlineNelderMead(nm_.vertex(0), steps, options_);
    ++restarts_;
    since_check_ = 0;
    return true;
  }

  std::string id_;
  AdaptedSpace space_;
  OnlineNelderMead nm_;
  OnlineNelderMead::Options options_;
  RecoveryOptions recovery_;
  double t_p_;
  double samples_ = 800.0, f_s_ = 100e3;  // J_noise's N and f_s, from the observations
  bool checking_ = false;                  // the next ask re-measures the best vertex ...
  std::vector<double> check_point_;        // ... which is this (vertex 0 when the check was due)
  std::int64_t since_check_ = 0;
  std::int64_t restarts_ = 0;
  double sigma_sum_ = 0.0;                 // estimate_noise: Σ of the per-operation σ estimates
  std::int64_t sigma_count_ = 0;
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
