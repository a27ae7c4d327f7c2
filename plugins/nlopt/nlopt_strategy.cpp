// nlopt: NLopt's derivative-free local algorithms on J_IM, one evaluation per operation (plugins/nlopt/README.md).
//
// A run is one nlopt_optimize call on a private thread (NloptWorker). When it returns (converged, or its
// budget of restart_every evaluations is spent) the strategy restarts from the best point told so far. The
// saved state is the journal of costs told since the last restart plus where that run started: loading
// replays the journal into a fresh run with the same seed, which reproduces the run exactly; the journal never
// holds more than restart_every costs.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "../common/adapted_space.hpp"
#include "../common/nelder_mead_strategy.hpp"  // im_cost_of
#include "../common/state_codec.hpp"
#include "nlopt_worker.hpp"
#include "r2r/sdk/options.hpp"
#include "r2r/sdk/strategy.hpp"

namespace {

using r2r::plugins::AdaptedSpace;
using r2r::plugins::Fnv1a;
using r2r::plugins::NloptSettings;
using r2r::plugins::NloptWorker;
using r2r::plugins::StateReader;
using r2r::plugins::StateWriter;

constexpr const char* kId = "nlopt";
constexpr int kFormat = 1;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Algorithm {
  const char* name;
  nlopt_algorithm value;
};
constexpr Algorithm kAlgorithms[] = {{"LN_SBPLX", NLOPT_LN_SBPLX},
                                     {"LN_BOBYQA", NLOPT_LN_BOBYQA},
                                     {"LN_COBYLA", NLOPT_LN_COBYLA},
                                     {"LN_NELDERMEAD", NLOPT_LN_NELDERMEAD}};

NloptSettings parse_settings(const r2r::sdk::Problem& problem, const AdaptedSpace& space) {
  r2r::sdk::OptionReader opts(kId, problem.options_yaml);
  NloptSettings s;
  const std::string name =
      opts.choice("algorithm", "LN_SBPLX", {"LN_SBPLX", "LN_BOBYQA", "LN_COBYLA", "LN_NELDERMEAD"});
  for (const Algorithm& a : kAlgorithms)
    if (name == a.name) s.algorithm = a.value;
  const std::int64_t every = opts.integer("restart_every", 200);
  opts.check(every >= 1 && every <= 100000, "restart_every", "must be an integer in 1..100000");
  s.max_evaluations = static_cast<int>(every);
  s.xtol_rel = opts.number("xtol_rel", 1e-6);
  opts.check(std::isfinite(s.xtol_rel) && s.xtol_rel >= 0.0, "xtol_rel", "must be a number >= 0");
  s.ftol_rel = opts.number("ftol_rel", 0.0);
  opts.check(std::isfinite(s.ftol_rel) && s.ftol_rel >= 0.0, "ftol_rel", "must be a number >= 0");
  opts.finish();
  for (std::size_t k = 0; k < space.dimension(); ++k) {
    s.lower.push_back(space.lower(k));
    s.upper.push_back(space.upper(k));
  }
  s.initial_steps = space.steps();
  return s;
}

// The seed of run `restart`: distinct per run, reproducible from the state alone (SplitMix64 finaliser).
unsigned long run_seed(std::uint64_t seed, std::uint64_t restart) {
  std::uint64_t z = seed + (restart + 1) * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return static_cast<unsigned long>(z ^ (z >> 31));
}

// Everything that determines the next asks. Its evolution depends only on (settings, seed, start, costs told).
struct Run {
  std::uint64_t restart = 0;         // index of the current NLopt run
  std::vector<double> start;         // where it started
  std::vector<double> start_best;    // the best point when it started ...
  double start_best_cost = kInf;     // ... and its cost
  std::uint64_t start_evaluations = 0;
  std::vector<double> journal;       // costs told during this run, as told
  std::vector<double> best;
  double best_cost = kInf;
  std::uint64_t evaluations = 0;
  double run_worst = -kInf, run_best = kInf;  // finite costs of this run (for the penalty)
  std::vector<double> pending;       // the point asked
  std::unique_ptr<NloptWorker> worker;
};

class NloptStrategy final : public r2r::sdk::Strategy {
 public:
  explicit NloptStrategy(const r2r::sdk::Problem& problem)
      : space_(problem, kId), settings_(parse_settings(problem, space_)), seed_(problem.seed),
        fingerprint_(fingerprint()) {
    run_ = begin(0, space_.start(), space_.start(), kInf, 0);
  }

  void ask(r2r::sdk::ThetaOut theta) override { space_.to_theta(run_->pending, theta); }

  void tell(const r2r::sdk::Observation& obs) override {
    if (!space_.same_point(run_->pending, obs.theta_asked))
      throw r2r::sdk::Error(R2R_ERR_PROTOCOL, std::string(kId) + ": the observation's theta_asked is not the "
                                                                  "point this strategy asked");
    double J = kInf;  // §7: a failed ask is +∞; fallback data belong to theta_used, not to the asked point
    if (obs.cost_forced())
      J = obs.forced_cost;
    else if (!obs.fallback && obs.asked_feasible && obs.asked_in_bounds)
      J = r2r::plugins::im_cost_of(obs, kId);
    advance(*run_, J);
  }

  double best(r2r::sdk::ThetaOut theta) override {
    space_.to_theta(run_->best, theta);
    return run_->best_cost;
  }

  std::string save_state() override {
    const Run& r = *run_;
    StateWriter w(kId, kFormat, fingerprint_);
    w.integer("restart", static_cast<std::int64_t>(r.restart));
    w.numbers("start", r.start);
    w.numbers("start_best", r.start_best);
    w.number("start_best_cost", r.start_best_cost);
    w.integer("start_evaluations", static_cast<std::int64_t>(r.start_evaluations));
    w.numbers("journal", r.journal);
    // Redundant with the replay; kept to detect a state that does not replay (another NLopt build, corruption).
    w.numbers("best", r.best);
    w.number("best_cost", r.best_cost);
    w.numbers("pending", r.pending);
    return w.finish();
  }

  void load_state(std::string_view bytes) override {
    StateReader in(bytes, kId, kFormat, fingerprint_);
    const std::size_t n = space_.dimension();
    const std::int64_t restart = in.integer("restart");
    const std::vector<double> start = in.numbers("start", n);
    const std::vector<double> start_best = in.numbers("start_best", n);
    const double start_best_cost = in.number("start_best_cost");
    const std::int64_t start_evaluations = in.integer("start_evaluations");
    const std::vector<double> journal = in.numbers("journal");
    const std::vector<double> best = in.numbers("best", n);
    const double best_cost = in.number("best_cost");
    const std::vector<double> pending = in.numbers("pending", n);
    in.finish();
    if (restart < 0 || start_evaluations < 0) in.fail("negative counter");
    if (journal.size() > static_cast<std::size_t>(settings_.max_evaluations))
      in.fail("journal of " + std::to_string(journal.size()) + " costs exceeds restart_every");
    if (!space_.in_bounds(start)) in.fail("start point outside the bounds");

    std::unique_ptr<Run> replay = begin(static_cast<std::uint64_t>(restart), start, start_best, start_best_cost,
                                        static_cast<std::uint64_t>(start_evaluations));
    for (double cost : journal) {
      if (replay->restart != static_cast<std::uint64_t>(restart)) break;  // ended early: does not replay
      advance(*replay, cost);
    }
    const auto same = [](const std::vector<double>& a, const std::vector<double>& b) {
      return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](double x, double y) {
               return std::memcmp(&x, &y, sizeof x) == 0;
             });
    };
    if (replay->restart != static_cast<std::uint64_t>(restart) || replay->journal.size() != journal.size() ||
        !same(replay->best, best) || !same({replay->best_cost}, {best_cost}) || !same(replay->pending, pending))
      in.fail("the journal does not replay to the saved point (state from another NLopt build, or corrupt)");
    run_ = std::move(replay);  // the old run's thread is stopped and joined here
  }

 private:
  std::uint64_t fingerprint() const {
    Fnv1a h = space_.fingerprint();
    h.integer(settings_.algorithm).integer(settings_.max_evaluations).number(settings_.xtol_rel);
    h.number(settings_.ftol_rel);
    return h.value();
  }

  // Starts NLopt run `restart` at `start` and waits for its first point.
  std::unique_ptr<Run> begin(std::uint64_t restart, std::vector<double> start, std::vector<double> best,
                             double best_cost, std::uint64_t evaluations) const {
    auto r = std::make_unique<Run>();
    r->restart = restart;
    r->start = start;
    r->start_best = best;
    r->start_best_cost = best_cost;
    r->start_evaluations = evaluations;
    r->best = std::move(best);
    r->best_cost = best_cost;
    r->evaluations = evaluations;
    launch(*r, std::move(start));
    return r;
  }

  void launch(Run& r, std::vector<double> start) const {
    r.worker = std::make_unique<NloptWorker>(settings_, std::move(start), run_seed(seed_, r.restart));
    const NloptWorker::Request q = r.worker->next();
    if (q.ended)
      throw r2r::sdk::Error(R2R_ERR_INVALID_OPTIONS,
                            std::string(kId) + ": NLopt stopped before its first evaluation (result " +
                                std::to_string(static_cast<int>(q.result)) +
                                (q.message.empty() ? "" : ": " + q.message) + "); try another algorithm");
    accept_point(r, q.x);
  }

  // Asks stay finite and inside the bounds whatever NLopt proposes (NLopt's bounded algorithms already do).
  void accept_point(Run& r, const std::vector<double>& x) const { r.pending = space_.clamp(x); }

  // Non-finite costs (failed asks, NaN) reach NLopt as a penalty worse than anything this run has seen:
  // the model-based algorithms (BOBYQA, COBYLA) break on ∞, the comparison-based ones rank it the same.
  static double penalised(const Run& r, double J) {
    if (std::isfinite(J)) return J;
    if (!std::isfinite(r.run_worst)) return HUGE_VAL;
    return r.run_worst + std::max({10.0 * (r.run_worst - r.run_best), std::abs(r.run_worst), 1e-300});
  }

  // One told cost: bookkeeping, NLopt's next point, and a restart from the best point when the run is over.
  void advance(Run& r, double J) const {
    ++r.evaluations;
    r.journal.push_back(J);
    if (std::isfinite(J)) {
      if (J < r.best_cost) {  // strict: a tie keeps the older best
        r.best = r.pending;
        r.best_cost = J;
      }
      r.run_worst = std::max(r.run_worst, J);
      r.run_best = std::min(r.run_best, J);
    }
    r.worker->answer(penalised(r, J));
    const NloptWorker::Request q = r.worker->next();
    const bool finite = std::all_of(q.x.begin(), q.x.end(), [](double v) { return std::isfinite(v); });
    if (!q.ended && finite) {
      accept_point(r, q.x);
      return;
    }
    // Restart: converged, budget spent, or NLopt produced a non-finite point. The journal starts afresh.
    r.worker.reset();
    ++r.restart;
    r.start = r.best;
    r.start_best = r.best;
    r.start_best_cost = r.best_cost;
    r.start_evaluations = r.evaluations;
    r.journal.clear();
    r.run_worst = -kInf;
    r.run_best = kInf;
    launch(r, r.best);
  }

  AdaptedSpace space_;
  NloptSettings settings_;
  std::uint64_t seed_;
  std::uint64_t fingerprint_;
  std::unique_ptr<Run> run_;
};

}  // namespace

R2R_EXPORT_STRATEGY(NloptStrategy, "nlopt", "1.0.0")
