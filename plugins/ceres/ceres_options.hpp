// The options of the `ceres` strategy (plugins/ceres/README.md), read and checked once at create.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "../common/nelder_mead_strategy.hpp"  // read_nelder_mead_options
#include "../common/state_codec.hpp"
#include "current_fit.hpp"
#include "r2r/defaults.hpp"
#include "r2r/sdk/options.hpp"

namespace r2r::plugins {

struct CeresOptions {
  FitSettings fit;
  int window = 1;                  // operations whose data each fit uses (the newest M)
  double model_tolerance = 0.05;   // relative residual above which the model does not explain the current
  bool safeguard = true;           // Nelder–Mead on J_IM while the model does not explain the data
  bool twin = false;               // ask the minimiser of J_IM on the fitted model rather than the fit
  // Restarts (plugins/ceres/README.md): a fit whose relative residual exceeds restart_factor × the lowest any fit
  // reached (at least kExactResidual), or whose point the host refused, is repeated from other starts.
  bool restart = true;
  double restart_factor = 100.0;   // > 1
  double restart_shift = 0.02;     // displacement of x9 (θ9/θ9,nom) on each side of the last fit, (0, 0.5]
  OnlineNelderMead::Options nelder_mead;
  // A fresh start whose relative residual is at most refit_above × the last converged fit's is kept without a
  // solve (it explains the new data as well as the fit explained its own: under noise, the noise floor).
  // 0: refit unless the start reproduces the data to rounding (kExactResidual).
  double refit_above = 1.1;
  // Seconds one tell may spend fitting (0: no limit); past it the strategy keeps its best θ̂ (fit_status).
  double time_limit = 0.0;
  // Levenberg–Marquardt iterations (linearisations) one tell may spend on its fits (0: no limit); a fit that has
  // not finished goes on at the next operation, on that operation's data, and the ask meanwhile is the best θ̂
  // known. Deterministic, unlike time_limit.
  int iterations_per_operation = 20;

  Fnv1a fingerprint() const {
    Fnv1a h;
    h.integer(static_cast<int>(fit.loss)).number(fit.loss_scale).number(fit.relative_step);
    h.integer(fit.max_iterations).integer(fit.stages).integer(fit.substeps).integer(window).number(model_tolerance);
    h.integer(safeguard ? 1 : 0).integer(twin ? 1 : 0).number(nelder_mead.tol_x);
    // The restart options join the fingerprint only when they differ from their defaults: a state saved before
    // restarts existed (format 1) belongs to the same problem as one saved with the default restarts.
    if (!restart || restart_factor != 100.0 || restart_shift != 0.02)
      h.integer(restart ? 1 : 0).number(restart_factor).number(restart_shift);
    // Likewise the options of the fast refit (a time limit changes what a turn can do, not the problem).
    if (fit.jacobian != FitJacobian::tangent || refit_above != 1.1)
      h.integer(static_cast<int>(fit.jacobian)).number(refit_above);
    return h;
  }
};

inline CeresOptions read_ceres_options(const std::string& yaml) {
  sdk::OptionReader opts("ceres", yaml);
  CeresOptions o;
  const std::string loss = opts.choice("loss", "none", {"none", "huber", "cauchy"});
  o.fit.loss = loss == "huber" ? FitLoss::huber : loss == "cauchy" ? FitLoss::cauchy : FitLoss::none;
  o.fit.loss_scale = opts.number("loss_scale", o.fit.loss_scale);
  opts.check(std::isfinite(o.fit.loss_scale) && o.fit.loss_scale > 0.0, "loss_scale", "must be a current > 0 A");
  o.fit.jacobian = opts.choice("jacobian", "tangent", {"tangent", "central"}) == "central" ? FitJacobian::central
                                                                                          : FitJacobian::tangent;
  o.fit.relative_step = opts.number("relative_step", o.fit.relative_step);
  opts.check(std::isfinite(o.fit.relative_step) && o.fit.relative_step >= 1e-10 && o.fit.relative_step <= 1e-2,
             "relative_step", "must be a number in [1e-10, 1e-2]");
  const std::int64_t iterations = opts.integer("max_iterations", o.fit.max_iterations);
  opts.check(iterations >= 1 && iterations <= 1000, "max_iterations", "must be an integer in 1..1000");
  o.fit.max_iterations = static_cast<int>(iterations);
  const std::int64_t stages = opts.integer("stages", o.fit.stages);
  opts.check(stages >= 1 && stages <= 20, "stages", "must be an integer in 1..20");
  o.fit.stages = static_cast<int>(stages);
  const std::int64_t substeps = opts.integer("substeps", defaults::kSubsteps);
  opts.check(substeps >= 1 && substeps <= 64, "substeps", "must be an integer in 1..64");
  o.fit.substeps = static_cast<int>(substeps);
  const std::int64_t window = opts.integer("window", o.window);
  opts.check(window >= 1 && window <= 20, "window", "must be an integer in 1..20");
  o.window = static_cast<int>(window);
  o.model_tolerance = opts.number("model_tolerance", o.model_tolerance);
  opts.check(std::isfinite(o.model_tolerance) && o.model_tolerance > 0.0, "model_tolerance", "must be a number > 0");
  o.safeguard = opts.choice("safeguard", "nelder_mead", {"nelder_mead", "none"}) == "nelder_mead";
  o.twin = opts.choice("propose", "fit", {"fit", "twin"}) == "twin";
  o.restart = opts.boolean("restart", o.restart);
  o.restart_factor = opts.number("restart_factor", o.restart_factor);
  opts.check(std::isfinite(o.restart_factor) && o.restart_factor > 1.0, "restart_factor", "must be a number > 1");
  o.restart_shift = opts.number("restart_shift", o.restart_shift);
  opts.check(std::isfinite(o.restart_shift) && o.restart_shift > 0.0 && o.restart_shift <= 0.5, "restart_shift",
             "must be a number in (0, 0.5]");
  o.refit_above = opts.number("refit_above", o.refit_above);
  opts.check(std::isfinite(o.refit_above) && (o.refit_above == 0.0 || o.refit_above >= 1.0), "refit_above",
             "must be 0 (refit every operation) or a factor >= 1");
  o.time_limit = opts.number("time_limit", o.time_limit);
  opts.check(std::isfinite(o.time_limit) && o.time_limit >= 0.0, "time_limit",
             "must be a duration >= 0 s (0: no limit)");
  const std::int64_t budget = opts.integer("iterations_per_operation", o.iterations_per_operation);
  opts.check(budget == 0 || (budget >= 2 && budget <= 100000), "iterations_per_operation",
             "must be 0 (no limit) or an integer in 2..100000 (a solve needs 2: its first linearisation and a step)");
  o.iterations_per_operation = static_cast<int>(budget);
  o.nelder_mead = read_nelder_mead_options(opts);
  opts.finish();
  return o;
}

}  // namespace r2r::plugins
