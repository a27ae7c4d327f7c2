// ceres: identify θ from the whole current residual, then ask for the identified θ̂ (plugins/ceres/README.md).
//
// After each operation the hybrid model with its stops is fitted to the measured current under the applied
// voltage (current_fit.hpp), warm-started from the previous fit, over the newest `window` operations. The next
// ask is the fit: the adapted components of θ̂ (under `paper` the stop coordinates θ8, θ9 are fitted as nuisance
// parameters and asked at their nominal values). Data of every operation are used, fallbacks included: the fit
// needs only the voltage that was applied and the current it produced, not the θ̂ behind them.
//
// Safeguard: when the fitted model does not explain the measured current (relative residual above
// `model_tolerance`: a plant outside the model class, heavy noise) or when the host refused
// the fitted point (infeasible, out of bounds), the strategy searches on J_IM with the online Nelder–Mead of
// §7 from the best point told, until a fit explains the data again with a point that was not refused.
//
// Restarts: a fit warm-started from the last one can stay in a spurious minimum. The residual has a kink where the
// model's closed stop θ9 sits at the end of the asked reference (the start of every fit: the ask is the last fit),
// and on a device whose θ9 the first operation did not show (the armature hovered short of the stop) the fit can
// stay there, compensating with the damping θ2 on its bound (J 50× the numerical floor for ever). A fit far above
// the lowest residual the fits reached, or whose point the host refused, is therefore repeated from x9 displaced
// to either side of the last fit and from θ_nom (with `stages`, then twice as many horizons), keeping the lowest.
//
// `propose: twin` asks instead the minimiser of J_IM on the fitted model (twin_proposal.hpp): under `paper`, where
// the fit itself (θ̂ = θ with nominal stops) tracks poorly (§4), that is the compromise R2R-IM converges to.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "../common/adapted_space.hpp"
#include "../common/nelder_mead_state.hpp"
#include "../common/nelder_mead_strategy.hpp"  // im_cost_of
#include "../common/online_nelder_mead.hpp"
#include "../common/state_codec.hpp"
#include "ceres_options.hpp"
#include "current_fit.hpp"
#include "twin_proposal.hpp"
#include "r2r/defaults.hpp"
#include "r2r/sdk/strategy.hpp"

namespace {

using r2r::plugins::AdaptedSpace;
using r2r::plugins::CeresOptions;
using r2r::plugins::FitData;
using r2r::plugins::FitModel;
using r2r::plugins::FitResult;
using r2r::plugins::Fnv1a;
using r2r::plugins::OnlineNelderMead;
using r2r::plugins::StateReader;
using r2r::plugins::StateWriter;

constexpr const char* kId = "ceres";
// Format 2 adds the restart state (fit_floor, restart_backoff, restart_wait, restarts); format 3 the refit's
// status (keep_reference, fit_status, time_limited, failed_fits); format 4 the fit under way (job, ...,
// budget_limited). Formats 1 to 3 still load (with no fit under way).
constexpr int kFormat = 4;
constexpr double kInf = std::numeric_limits<double>::infinity();
// A fitted point within this distance (max-norm in x) of a point the host refused is that point again.
constexpr double kRefusedRadius = 1e-6;
// While the model does not explain the data the fit is retried after 1, 2, 4, ... operations, at most this many:
// a plant outside the model class should not cost a fit per operation.
constexpr std::int64_t kMaxFitBackoff = 64;
// propose: twin — the twin is minimised again only when the fit moved by more than this (max-norm in x); the
// first minimisation starts with this many Nelder–Mead evaluations on the twin (later ones start from the last
// minimiser, in its basin).
constexpr double kTwinRefit = 1e-4;
constexpr int kTwinSearch = 600;
// A restart that did not resolve its trigger waits 1, 2, 4, ... fits before the next one, at most this many: a
// plant whose residual jumps for other reasons should not cost four extra fits per operation.
constexpr std::int64_t kMaxRestartBackoff = 64;
// How far below θ10's lower bound the fit may go, in ε = θ10 R_nom (fit_model).
constexpr double kTheta10Margin = 0.05;

enum class Mode : int { fit = 0, search = 1 };  // values are part of the saved state

// What the last tell's fit did (saved as `fit_status`: the strategy's word on its last turn).
enum class FitStatus : int {
  none = 0,        // no fit yet, or no new data, or waiting (the model did not explain the data)
  fitted = 1,      // refitted
  kept = 2,        // the start explained the new data as well as the last fit: kept without a solve
  time_limit = 3,  // the time limit ended the fit: the better of the start and the fit so far is kept
  failed = 4,      // the fit failed (diverged, left the model's domain, non-finite): the last fit is kept
  in_progress = 5,  // iterations_per_operation ended the turn: the fit goes on at the next tell, the best θ̂ is kept
};

// The fit under way across tells (iterations_per_operation, time_limit); values are part of the saved state.
enum class Job : int {
  none = 0,     // no fit under way: the next tell starts one from the last fit
  fit = 1,      // the fit from the last fit, under way (progress_)
  restart = 2,  // the restarts: start restart_start_ begun (running_, progress_) or next
};

// The model the fits simulate: the problem's geometry, θ_nom, the adapted components plus θ8, θ9.
FitModel fit_model(const r2r::sdk::Problem& p, const AdaptedSpace& space) {
  FitModel m;
  const r2r::sdk::Geometry& g = p.geometry;
  m.timeline = r2r::Timeline{g.t_p, g.T, g.t_f, g.f_s, g.margin, g.margin_ramp};
  m.z_min = g.z_min;
  m.z_max = g.z_max;
  if (p.sensor.active()) {
    r2r::MeasurementChainOptions chain;
    chain.current_sensor = {p.sensor.gain, p.sensor.offset, p.sensor.cutoff, p.sensor.order, p.sensor.q,
                            p.sensor.delay};
    m.sensor.emplace(chain, m.timeline, r2r::SupplyLimits{g.u_min, g.u_max});
  }
  for (int j = 1; j <= r2r::Theta::kSize; ++j) {
    m.theta_nominal(j) = p.theta_nominal[static_cast<std::size_t>(j - 1)];
    m.scale(j) = p.scale(j);
  }
  m.free = p.adapted;
  for (int stop : {8, 9})
    if (std::find(m.free.begin(), m.free.end(), stop) == m.free.end()) m.free.push_back(stop);
  std::sort(m.free.begin(), m.free.end());
  for (int j : m.free) {
    const auto it = std::find(p.adapted.begin(), p.adapted.end(), j);
    const bool adapted = it != p.adapted.end();
    const std::size_t k = static_cast<std::size_t>(it - p.adapted.begin());
    // Nuisance stops get the default bounds of an adapted component.
    m.lower.push_back(adapted ? space.lower(k) : r2r::defaults::kBoundLower);
    m.upper.push_back(adapted ? space.upper(k) : r2r::defaults::kBoundUpper);
  }
  // θ10's box reaches ε = −0.05 below its lower bound (at R_nom): θ10 = 0, the plant without an eddy loop, is the
  // usual lower bound and the truth of such a plant, and a fit whose optimum lies on a bound converges linearly
  // (Ceres projects its steps onto the box: ~50 iterations a stage, against ~5 inside it). The model continues
  // smoothly through ε = 0 (docs/model.md), and the ask is clamped into the problem's box.
  if (const auto it = std::find(m.free.begin(), m.free.end(), r2r::Theta::kEddy); it != m.free.end()) {
    const std::size_t k = static_cast<std::size_t>(it - m.free.begin());
    m.lower[k] -= kTheta10Margin / (m.scale(r2r::Theta::kEddy) * m.theta_nominal(7));
  }
  // Every point of the fit's box must be a device: θ8 > θ9 (a positive k_g). Where the boxes of θ8 and θ9 overlap
  // they are split at the geometric mean of the nominal stop coordinates (x = 1 stays inside both), so that no
  // step or difference quotient of the fit ever leaves the model's domain.
  const auto at = [&](int j) { return static_cast<std::size_t>(std::find(m.free.begin(), m.free.end(), j) - m.free.begin()); };
  const std::size_t k8 = at(8), k9 = at(9);
  const double nom8 = m.theta_nominal(8), nom9 = m.theta_nominal(9);
  if (m.upper[k9] * nom9 >= m.lower[k8] * nom8) {
    const double split = std::sqrt(nom8 * nom9);
    m.upper[k9] = std::min(m.upper[k9], split / nom9);
    m.lower[k8] = std::max(m.lower[k8], split / nom8 * (1.0 + 1e-9));
  }
  return m;
}

// Whether the geometry allows simulating the model at all (a host may pass none, e.g. through the raw ABI).
bool geometry_usable(const FitModel& m) {
  return m.timeline.validate().empty() && std::isfinite(m.z_min) && std::isfinite(m.z_max) && m.z_max > m.z_min;
}

bool all_finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

double max_abs_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

class CeresStrategy final : public r2r::sdk::Strategy {
 public:
  explicit CeresStrategy(const r2r::sdk::Problem& problem)
      : options_(r2r::plugins::read_ceres_options(problem.options_yaml)),
        space_(problem, kId),
        model_(fit_model(problem, space_)),
        geometry_ok_(geometry_usable(model_)),
        fingerprint_(fingerprint()),
        proposal_(space_.start()),
        x_fit_(model_.free.size(), 1.0),
        refused_(space_.start()),
        best_(space_.start()),
        nm_(space_.start(), space_.steps(), options_.nelder_mead),
        supply_{problem.geometry.u_min, problem.geometry.u_max} {}

  void ask(r2r::sdk::ThetaOut theta) override { space_.to_theta(current_ask(), theta); }

  void tell(const r2r::sdk::Observation& obs) override {
    const std::vector<double> asked = current_ask();
    if (!space_.same_point(asked, obs.theta_asked))
      throw r2r::sdk::Error(R2R_ERR_PROTOCOL, std::string(kId) + ": the observation's theta_asked is not the point "
                                                                  "this strategy asked");
    // §7: a failed ask is +∞; the data of a fallback belong to theta_used, never to the asked point.
    const bool refused = obs.cost_forced() || obs.fallback || !obs.asked_feasible || !obs.asked_in_bounds ||
                         !space_.in_bounds(asked);
    const double J = obs.cost_forced() ? obs.forced_cost : refused ? kInf : r2r::plugins::im_cost_of(obs, kId);
    const double ranked = std::isfinite(J) ? J : kInf;
    if (ranked < best_cost_) {  // strict: a tie keeps the older best
      best_ = asked;
      best_cost_ = ranked;
    }
    if (mode_ == Mode::search) nm_.tell(J);
    const bool fit_refused = mode_ == Mode::fit && refused;
    if (fit_refused) {
      refused_ = proposal_;
      has_refused_ = true;
    }

    // The data are about the device whatever θ̂ produced them. Without new data (no usable samples) nothing
    // changes what the model explains: fit mode stays, unless its point was refused.
    const bool fresh = absorb(obs);
    fit_status_ = FitStatus::none;
    turn_iterations_ = 0;
    bool trusted = !fresh && mode_ == Mode::fit;
    if (fresh && fit_wait_ > 0) {
      --fit_wait_;  // the model did not explain the last data: retry later, not after every operation
    } else if (fresh) {
      trusted = fit_turn(fit_refused);
    }
    std::vector<double> candidate = proposal_of(x_fit_);
    if (options_.twin && trusted) {
      // The twin is minimised for a finished fit: while one is under way the last twin's answer stands (a fit
      // that moves every operation would re-solve the twin every operation, 0.1–0.6 s each).
      if (job_ == Job::none) {
        candidate = twin_proposal(candidate);
      } else if (has_twin_) {
        candidate = twin_x_;
      }
    }
    if (!all_finite(candidate)) {  // no NaN ever leaves ask(): the best point told stands in
      candidate = best_;
      trusted = false;
      fit_status_ = FitStatus::failed;
      ++failed_fits_;
    }
    const bool repeats_refused = has_refused_ && max_abs_difference(candidate, refused_) <= kRefusedRadius;

    if ((trusted || !options_.safeguard) && !repeats_refused) {
      mode_ = Mode::fit;
      proposal_ = candidate;
    } else if (!options_.safeguard) {
      mode_ = Mode::fit;  // no safeguard: stay at the best point rather than repeat a refused one
      proposal_ = best_;
    } else if (mode_ == Mode::fit) {
      // Start the search at the best point told (its first ask re-measures it).
      nm_ = OnlineNelderMead(best_, space_.steps(), options_.nelder_mead);
      mode_ = Mode::search;
    }
  }

  double best(r2r::sdk::ThetaOut theta) override {
    space_.to_theta(best_, theta);
    return best_cost_;
  }

  std::string save_state() override {
    StateWriter w(kId, kFormat, fingerprint_);
    w.integer("mode", static_cast<int>(mode_));
    w.numbers("proposal", proposal_);
    w.numbers("x_fit", x_fit_);
    w.integer("has_refused", has_refused_ ? 1 : 0);
    w.numbers("refused", refused_);
    w.numbers("best", best_);
    w.number("best_cost", best_cost_);
    r2r::plugins::write_nelder_mead(w, "nm_", nm_);
    w.number("fit_residual", fit_residual_);
    w.integer("fit_backoff", fit_backoff_);
    w.integer("fit_wait", fit_wait_);
    w.number("fit_floor", fit_floor_);
    w.integer("restart_backoff", restart_backoff_);
    w.integer("restart_wait", restart_wait_);
    w.integer("restarts", restarts_);
    w.number("keep_reference", keep_reference_);
    w.integer("fit_status", static_cast<int>(fit_status_));
    w.integer("time_limited", time_limited_);
    w.integer("failed_fits", failed_fits_);
    w.integer("budget_limited", budget_limited_);
    w.integer("turn_iterations", turn_iterations_);
    w.integer("job", static_cast<int>(job_));
    w.numbers("job_base", job_ == Job::none ? std::vector<double>{} : job_base_);
    w.integer("job_ok", job_ok_ ? 1 : 0);
    w.integer("job_refitted", job_refitted_ ? 1 : 0);
    w.integer("restart_start", restart_start_);
    w.number("restart_goal", restart_goal_);
    w.integer("running", running_ ? 1 : 0);
    w.numbers("progress_x", running_ ? progress_.x : std::vector<double>{});
    w.integer("progress_stages", running_ ? progress_.stages : 0);
    w.integer("progress_stage", running_ ? progress_.stage : 0);
    w.integer("progress_stage_iterations", running_ ? progress_.stage_iterations : 0);
    w.integer("has_twin", has_twin_ ? 1 : 0);
    w.number("twin_R", twin_R_);
    w.numbers("twin_fit", twin_fit_);
    w.numbers("twin_x", twin_x_);
    w.integer("window", static_cast<std::int64_t>(window_.size()));
    for (const FitData& d : window_) {
      w.number("R", d.R);
      w.numbers("u", d.u);
      w.numbers("i", d.i);
    }
    return w.finish();
  }

  void load_state(std::string_view bytes) override {
    // Format 1 (before restarts) has the same fields but the restart state: it loads as a fresh restart state;
    // format 2 (before the refit's status) loads with no status and no reference for a kept start (the next tell
    // refits).
    const std::string_view format1 = "r2r-strategy-state ceres 1\n", format2 = "r2r-strategy-state ceres 2\n",
                           format3 = "r2r-strategy-state ceres 3\n";
    const int format = bytes.substr(0, format1.size()) == format1   ? 1
                       : bytes.substr(0, format2.size()) == format2 ? 2
                       : bytes.substr(0, format3.size()) == format3 ? 3
                                                                    : kFormat;
    StateReader r(bytes, kId, format, fingerprint_);
    const std::size_t n = space_.dimension();
    const std::int64_t mode = r.integer("mode");
    if (mode != static_cast<int>(Mode::fit) && mode != static_cast<int>(Mode::search)) r.fail("unknown mode");
    std::vector<double> proposal = r.numbers("proposal", n);
    std::vector<double> x_fit = r.numbers("x_fit", model_.free.size());
    const std::int64_t has_refused = r.integer("has_refused");
    std::vector<double> refused = r.numbers("refused", n);
    std::vector<double> best = r.numbers("best", n);
    const double best_cost = r.number("best_cost");
    OnlineNelderMead nm = nm_;
    r2r::plugins::read_nelder_mead(r, "nm_", &nm);
    const double fit_residual = r.number("fit_residual");
    if (!(fit_residual >= 0.0)) r.fail("negative or NaN fit residual");
    const std::int64_t backoff = r.integer("fit_backoff"), wait = r.integer("fit_wait");
    if (backoff < 1 || backoff > kMaxFitBackoff || wait < 0 || wait >= backoff) r.fail("inconsistent fit backoff");
    double fit_floor = kInf;
    std::int64_t restart_backoff = 1, restart_wait = 0, restarts = 0;
    if (format >= 2) {
      fit_floor = r.number("fit_floor");
      restart_backoff = r.integer("restart_backoff");
      restart_wait = r.integer("restart_wait");
      restarts = r.integer("restarts");
    }
    if (!(fit_floor >= 0.0)) r.fail("negative or NaN fit floor");
    if (restart_backoff < 1 || restart_backoff > kMaxRestartBackoff || restart_wait < 0 ||
        restart_wait >= restart_backoff || restarts < 0)
      r.fail("inconsistent restart backoff");
    double keep_reference = 0.0;
    std::int64_t fit_status = 0, time_limited = 0, failed_fits = 0;
    if (format >= 3) {
      keep_reference = r.number("keep_reference");
      fit_status = r.integer("fit_status");
      time_limited = r.integer("time_limited");
      failed_fits = r.integer("failed_fits");
    }
    if (!(keep_reference >= 0.0 && std::isfinite(keep_reference))) r.fail("keep_reference is not a residual >= 0");
    if (fit_status < 0 || fit_status > static_cast<int>(FitStatus::in_progress)) r.fail("unknown fit_status");
    if (time_limited < 0 || failed_fits < 0) r.fail("negative fit counts");
    // The fit under way (format 4).
    std::int64_t budget_limited = 0, turn_iterations = 0, job = 0, job_ok = 0, job_refitted = 0, restart_start = 0,
                 running = 0;
    double restart_goal = 0.0;
    std::vector<double> job_base;
    r2r::plugins::FitProgress progress;
    if (format >= 4) {
      budget_limited = r.integer("budget_limited");
      turn_iterations = r.integer("turn_iterations");
      job = r.integer("job");
      job_base = r.numbers("job_base", job == 0 ? 0 : model_.free.size());
      job_ok = r.integer("job_ok");
      job_refitted = r.integer("job_refitted");
      restart_start = r.integer("restart_start");
      restart_goal = r.number("restart_goal");
      running = r.integer("running");
      progress.x = r.numbers("progress_x", running == 1 ? model_.free.size() : 0);
      const std::int64_t stages = r.integer("progress_stages"), stage = r.integer("progress_stage"),
                         stage_iterations = r.integer("progress_stage_iterations");
      if (running == 1 && (stages < 1 || stages > 2 * options_.fit.stages || stage < 1 || stage > stages ||
                           stage_iterations < 0 || stage_iterations >= options_.fit.max_iterations))
        r.fail("inconsistent progress of the fit under way");
      progress.stages = static_cast<int>(stages);
      progress.stage = static_cast<int>(stage);
      progress.stage_iterations = static_cast<int>(stage_iterations);
    }
    if (budget_limited < 0 || turn_iterations < 0) r.fail("negative fit counts");
    if (job < 0 || job > static_cast<int>(Job::restart)) r.fail("unknown job");
    if (job_ok < 0 || job_ok > 1 || job_refitted < 0 || job_refitted > 1 || running < 0 || running > 1)
      r.fail("job_ok, job_refitted or running is not 0 or 1");
    // A fit under way is suspended in its solve (running) unless it is the restarts between two starts.
    if (restart_start < 0 || restart_start > 3 || (running == 1 && job == 0) ||
        (running == 0 && job == static_cast<int>(Job::fit)))
      r.fail("inconsistent fit under way");
    if (std::isnan(restart_goal) || restart_goal < 0.0) r.fail("restart_goal is not a residual >= 0");
    for (const std::vector<double>* v : {&job_base, &progress.x})
      for (double x : *v)
        if (!std::isfinite(x)) r.fail("non-finite point of the fit under way");
    const std::int64_t has_twin = r.integer("has_twin");
    const double twin_R = r.number("twin_R");
    std::vector<double> twin_fit = r.numbers("twin_fit", has_twin == 1 ? model_.free.size() : 0);
    std::vector<double> twin_x = r.numbers("twin_x", has_twin == 1 ? n : 0);
    if (has_twin != 0 && has_twin != 1) r.fail("has_twin is not 0 or 1");
    const std::int64_t count = r.integer("window");
    if (count < 0 || count > options_.window) r.fail("window of " + std::to_string(count) + " operations");
    std::vector<FitData> window(static_cast<std::size_t>(count));
    const auto samples = static_cast<std::size_t>(model_.timeline.samples());
    for (FitData& d : window) {
      d.R = r.number("R");
      d.u = r.numbers("u", samples);
      d.i = r.numbers("i", samples);
      if (!usable(d)) r.fail("non-finite window data");
    }
    r.finish();
    for (const std::vector<double>* v : {&proposal, &x_fit, &refused, &best})
      for (double x : *v)
        if (!std::isfinite(x)) r.fail("non-finite point");
    if (has_refused != 0 && has_refused != 1) r.fail("has_refused is not 0 or 1");
    if (count > 0 && !geometry_ok_) r.fail("window data for a problem without a usable geometry");

    mode_ = static_cast<Mode>(mode);
    proposal_ = std::move(proposal);
    x_fit_ = std::move(x_fit);
    has_refused_ = has_refused == 1;
    refused_ = std::move(refused);
    best_ = std::move(best);
    best_cost_ = best_cost;
    nm_ = std::move(nm);
    window_ = std::move(window);
    fit_residual_ = fit_residual;
    has_twin_ = has_twin == 1;
    twin_R_ = twin_R;
    twin_fit_ = std::move(twin_fit);
    twin_x_ = std::move(twin_x);
    fit_backoff_ = backoff;
    fit_wait_ = wait;
    fit_floor_ = fit_floor;
    restart_backoff_ = restart_backoff;
    restart_wait_ = restart_wait;
    restarts_ = restarts;
    keep_reference_ = keep_reference;
    fit_status_ = static_cast<FitStatus>(fit_status);
    time_limited_ = time_limited;
    failed_fits_ = failed_fits;
    budget_limited_ = budget_limited;
    turn_iterations_ = turn_iterations;
    job_ = static_cast<Job>(job);
    job_base_ = std::move(job_base);
    job_ok_ = job_ok == 1;
    job_refitted_ = job_refitted == 1;
    restart_start_ = restart_start;
    restart_goal_ = restart_goal;
    running_ = running == 1;
    progress_ = std::move(progress);
  }

 private:
  const std::vector<double>& current_ask() const { return mode_ == Mode::fit ? proposal_ : nm_.ask(); }

  // The ask of a fitted x: its adapted components (the nuisance stops stay nominal: AdaptedSpace asks θ_nom
  // for every component it does not adapt).
  std::vector<double> proposal_of(const std::vector<double>& x) const {
    std::vector<double> p(space_.dimension());
    for (std::size_t k = 0; k < p.size(); ++k) {
      const int j = space_.problem().adapted[k];
      const auto at = std::find(model_.free.begin(), model_.free.end(), j) - model_.free.begin();
      p[k] = x[static_cast<std::size_t>(at)];
    }
    return space_.clamp(p);
  }

  // Whether this fit is repeated from other starts: it failed, or stayed restart_factor above the lowest residual
  // any fit reached (rounding, kExactResidual, at least), or the host refused the last fitted point; not while a
  // restart that did not help is backing off.
  bool wants_restart(const FitResult& fit, bool fit_refused) {
    if (!options_.restart) return false;
    const bool far =
        !fit.ok || fit.relative_residual > options_.restart_factor * std::max(fit_floor_, r2r::plugins::kExactResidual);
    if (!far && !fit_refused) return false;
    if (restart_wait_ > 0) {
      --restart_wait_;
      return false;
    }
    return true;
  }

  // One tell's fitting (plugins/ceres/README.md, "The refit"): the fit under way goes on, or a new one starts from
  // the last fit; a fit that ends may start the restarts. At most iterations_per_operation iterations in all (and
  // the time limit): what is not finished goes on at the next tell, on its data. Returns whether the model is
  // trusted; sets fit_status_.
  bool fit_turn(bool fit_refused) {
    // Under sensor noise the residual never falls below the noise: a start within twice the last fit's residual
    // is as near as a start can be, and needs no continuation; one within refit_above × the last converged
    // solve's explains the new data as well as that solve explained its own, and is kept without a solve. The
    // reference is the solve's residual, not a kept start's: a slow drift cannot ratchet it up unrefitted.
    r2r::plugins::FitLimits turn;
    if (options_.time_limit > 0.0)
      turn.deadline = r2r::plugins::FitLimits::Clock::now() +
                      std::chrono::duration_cast<r2r::plugins::FitLimits::Clock::duration>(
                          std::chrono::duration<double>(options_.time_limit));
    const int budget = options_.iterations_per_operation;
    int spent = 0;
    bool timed_out = false, done = false;
    while (true) {
      r2r::plugins::FitLimits limits = turn;
      if (budget > 0) {
        limits.iterations = budget - spent;
        if (limits.iterations < 2 && job_ != Job::none) break;  // not even one step left: the next tell goes on
      }
      FitResult fit;
      if (job_ == Job::none) {  // a new fit from the last one
        if (options_.refit_above > 0.0) limits.keep_residual = options_.refit_above * keep_reference_;
        job_base_ = x_fit_;
        job_ok_ = false;
        job_refitted_ = false;
        job_ = Job::fit;
        fit = r2r::plugins::fit_current(model_, options_.fit, window_, x_fit_, 2.0 * fit_residual_, limits);
      } else if (job_ == Job::fit) {
        fit = r2r::plugins::resume_fit(model_, options_.fit, window_, progress_, x_fit_, limits);
      } else {  // a restart's start: begun, or under way
        r2r::plugins::FitSettings settings = options_.fit;
        settings.stages = restart_start_ == 3 ? 2 * options_.fit.stages : options_.fit.stages;
        fit = running_ ? r2r::plugins::resume_fit(model_, settings, window_, progress_, x_fit_, limits)
                       : r2r::plugins::fit_current(model_, settings, window_, restart_point(), 0.0, limits);
      }
      spent += fit.iterations;
      turn_iterations_ = spent;
      running_ = fit.suspended;
      if (fit.suspended) progress_ = fit.progress;
      timed_out = fit.timed_out;
      job_refitted_ = job_refitted_ || fit.refitted;
      accept(fit);
      if (fit.suspended) break;
      if (job_ == Job::fit) {
        if (!wants_restart(fit, fit_refused)) {
          done = true;
          break;
        }
        ++restarts_;
        job_ = Job::restart;
        restart_start_ = 0;
        restart_goal_ = fit.ok ? fit.relative_residual / options_.restart_factor : kInf;
        continue;
      }
      // A restart's start ended: resolved once the fit is restart_factor below the one that triggered it.
      const bool resolved = job_ok_ && fit_residual_ <= restart_goal_;
      if (resolved || ++restart_start_ == 4) {
        restart_backoff_ = resolved ? 1 : std::min<std::int64_t>(2 * restart_backoff_, kMaxRestartBackoff);
        restart_wait_ = resolved ? 0 : restart_backoff_ - 1;
        done = true;
        break;
      }
    }
    if (!done) {
      // Cut short, the fit says nothing yet about whether the model explains the data: the fit mode stays, and
      // the ask is the best θ̂ the fits know; the fit goes on at the next tell. While the safeguard searches, a
      // best θ̂ that explains the data (and was not refused) is asked again rather than waiting for the fit to end
      // (the restarts can take tens of operations at a small budget).
      fit_status_ = timed_out ? FitStatus::time_limit : FitStatus::in_progress;
      ++(timed_out ? time_limited_ : budget_limited_);
      return mode_ == Mode::fit || (job_ok_ && fit_residual_ <= options_.model_tolerance);
    }
    job_ = Job::none;
    running_ = false;
    restart_start_ = 0;
    fit_status_ = !job_ok_ ? FitStatus::failed : job_refitted_ ? FitStatus::fitted : FitStatus::kept;
    if (fit_status_ == FitStatus::failed) ++failed_fits_;
    const bool trusted = job_ok_ && fit_residual_ <= options_.model_tolerance;
    fit_backoff_ = trusted ? 1 : std::min<std::int64_t>(2 * fit_backoff_, kMaxFitBackoff);
    fit_wait_ = trusted ? 0 : fit_backoff_ - 1;
    return trusted;
  }

  // A fit's answer becomes the last fit (the ask, the next warm start) when it is usable and, in a restart or
  // while a fit is under way, lower on this window than the last fit.
  void accept(const FitResult& fit) {
    if (!fit.ok) return;
    if (job_ == Job::restart && job_ok_) {
      const double now = r2r::plugins::relative_residual(model_, window_, x_fit_, options_.fit.substeps);
      if (!(fit.relative_residual < now)) return;
    }
    job_ok_ = true;
    x_fit_ = fit.x;
    fit_residual_ = fit.relative_residual;
    fit_floor_ = std::min(fit_floor_, fit.relative_residual);
    if (fit.refitted || fit.suspended) keep_reference_ = fit.converged ? fit.relative_residual : 0.0;
  }

  // The start of restart start `restart_start_`: x9 of the fit's start displaced by −shift, +shift, then θ_nom
  // (with `stages`, then twice as many horizons).
  std::vector<double> restart_point() const {
    if (restart_start_ >= 2) return std::vector<double>(model_.free.size(), 1.0);
    const std::size_t k9 =
        static_cast<std::size_t>(std::find(model_.free.begin(), model_.free.end(), 9) - model_.free.begin());
    std::vector<double> x = job_base_;
    x[k9] += (restart_start_ == 0 ? -1.0 : 1.0) * options_.restart_shift;
    return x;
  }

  // `propose: twin`: the minimiser of J_IM on the fitted model, solved again only when the fit (or R̂) changed.
  // With every fitted component adapted (`stops`) the fit itself is the minimiser (J = 0 there).
  std::vector<double> twin_proposal(const std::vector<double>& fitted) {
    if (model_.free.size() == space_.dimension()) return fitted;
    const double R = window_.back().R;
    // R̂ = u_hold/i_ss differs in its last bits from operation to operation: compare it relatively.
    if (has_twin_ && std::abs(twin_R_ - R) <= kTwinRefit * R && max_abs_difference(twin_fit_, x_fit_) <= kTwinRefit)
      return twin_x_;
    r2r::plugins::TwinProblem p;
    p.device = r2r::plugins::theta_of_fit(model_, x_fit_, R);
    p.theta_nominal = model_.theta_nominal;
    p.scale = model_.scale;
    p.adapted = space_.problem().adapted;
    for (std::size_t k = 0; k < space_.dimension(); ++k) {
      p.lower.push_back(space_.lower(k));
      p.upper.push_back(space_.upper(k));
    }
    p.timeline = model_.timeline;
    p.supply = supply_;
    p.z_min = model_.z_min;
    p.z_max = model_.z_max;
    // From the last ask: the twin moves little between fits, and operation 1's θ_nom is where R2R-IM starts too.
    const r2r::plugins::TwinResult t =
        r2r::plugins::minimise_on_twin(p, options_.fit, proposal_, has_twin_ ? 0 : kTwinSearch);
    has_twin_ = true;
    twin_R_ = R;
    twin_fit_ = x_fit_;
    twin_x_ = t.ok ? t.x : fitted;
    return twin_x_;
  }

  bool usable(const FitData& d) const {
    const auto samples = static_cast<std::size_t>(model_.timeline.samples());
    if (!geometry_ok_ || d.u.size() != samples || d.i.size() != samples) return false;
    if (!(std::isfinite(d.R) && d.R > 0.0)) return false;
    for (std::size_t k = 0; k < samples; ++k)
      if (!std::isfinite(d.u[k]) || !std::isfinite(d.i[k])) return false;
    return true;
  }

  // Appends the operation's data to the window (dropping the oldest beyond `window`); false if unusable.
  bool absorb(const r2r::sdk::Observation& obs) {
    FitData d;
    d.u.assign(obs.u.begin(), obs.u.end());
    d.i.assign(obs.i.begin(), obs.i.end());
    // R̂ after the hold is this operation's coil resistance; theta_used(7) (the previous one) if it is missing.
    d.R = std::isfinite(obs.R_hat) && obs.R_hat > 0.0 ? obs.R_hat : obs.theta_used[6];
    if (!usable(d)) return false;
    window_.push_back(std::move(d));
    if (window_.size() > static_cast<std::size_t>(options_.window)) window_.erase(window_.begin());
    return true;
  }

  std::uint64_t fingerprint() const {
    Fnv1a h = space_.fingerprint();
    h.integer(static_cast<std::int64_t>(options_.fingerprint().value()));
    const r2r::Timeline& t = model_.timeline;
    h.number(t.t_p).number(t.T).number(t.t_f).number(t.f_s).number(t.margin).number(t.margin_ramp);
    h.number(model_.z_min).number(model_.z_max);
    return h.value();
  }

  CeresOptions options_;
  AdaptedSpace space_;
  FitModel model_;
  bool geometry_ok_;
  std::uint64_t fingerprint_;

  Mode mode_ = Mode::fit;
  std::vector<double> proposal_;  // the ask in fit mode (x of the adapted components)
  std::vector<double> x_fit_;     // the last fit over model_.free: the next fit's warm start
  bool has_refused_ = false;
  std::vector<double> refused_;   // the last fitted proposal the host refused
  std::vector<double> best_;
  double best_cost_ = kInf;
  OnlineNelderMead nm_;           // the safeguard's search (asks in search mode)
  std::vector<FitData> window_;   // the newest `window` operations' data, oldest first
  double fit_residual_ = 0.0;     // relative residual of the last successful fit
  std::int64_t fit_backoff_ = 1;  // operations between fit attempts while the model is not trusted
  std::int64_t fit_wait_ = 0;     // operations to wait before the next attempt
  double fit_floor_ = kInf;       // the lowest relative residual any fit reached (the restarts' reference)
  std::int64_t restart_backoff_ = 1;  // fits between restarts while restarts do not resolve their trigger
  std::int64_t restart_wait_ = 0;     // triggering fits to let pass before the next restart
  std::int64_t restarts_ = 0;         // restarts so far (reported in the saved state)
  double keep_reference_ = 0.0;       // residual of the last converged solve (0: none): refit_above's reference
  FitStatus fit_status_ = FitStatus::none;  // what the last tell's fit did (saved: fit_status)
  std::int64_t time_limited_ = 0;     // fits the time limit ended (saved)
  std::int64_t failed_fits_ = 0;      // fits that failed or returned a non-finite point (saved)
  // The fit under way (iterations_per_operation, time_limit): which, where its continuation stands, the start
  // it began from (the restarts displace x9 from it), whether any of its fits gave a usable point and refitted;
  // the restart start under way or next (0..3) and the residual that resolves the restarts.
  Job job_ = Job::none;
  bool running_ = false;          // progress_ holds a suspended fit of job_
  r2r::plugins::FitProgress progress_;
  std::vector<double> job_base_;
  bool job_ok_ = false;
  bool job_refitted_ = false;
  std::int64_t restart_start_ = 0;
  double restart_goal_ = 0.0;
  std::int64_t budget_limited_ = 0;  // tells the iteration budget ended with a fit under way (saved)
  std::int64_t turn_iterations_ = 0;  // iterations the last tell's fits spent (saved)
  r2r::SupplyLimits supply_;      // propose: twin computes profiles
  bool has_twin_ = false;         // propose: twin — the last twin solve: for which fit and R̂, and its answer
  double twin_R_ = 0.0;
  std::vector<double> twin_fit_;
  std::vector<double> twin_x_;
};

}  // namespace

R2R_EXPORT_STRATEGY(CeresStrategy, "ceres", "1.0.0")
