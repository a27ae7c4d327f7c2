// One NLopt run on a private thread, exchanging one evaluation at a time with the strategy.
//
// NLopt owns its loop (nlopt_optimize calls the objective); the case study's protocol owns ours (one
// evaluation per operation, ask → operate → tell). The worker runs nlopt_optimize on its own thread; the
// objective posts the point, blocks until the strategy answers with its cost, and returns it to NLopt. The
// exchange is strictly ping-pong, so the sequence of points depends only on the settings, the start point, the
// seed and the costs told: a run replays exactly.
#pragma once

#include <nlopt.h>

#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace r2r::plugins {

struct NloptSettings {
  nlopt_algorithm algorithm = NLOPT_LN_SBPLX;
  std::vector<double> lower, upper;  // bounds on x
  std::vector<double> initial_steps; // in x, one per coordinate (θ10 has its own, §11)
  double xtol_rel = 1e-6;            // per-run stopping tolerances (0: off)
  double ftol_rel = 0.0;
  int max_evaluations = 200;         // per run: the restart period bounding the journal
};

// Not copyable, not movable: the thread holds `this`.
class NloptWorker {
 public:
  struct Request {
    bool ended = false;         // the run is over (converged, budget spent, or failed)
    std::vector<double> x;      // !ended: the point to evaluate
    nlopt_result result = NLOPT_SUCCESS;  // ended: what nlopt_optimize returned
    std::string message;        // ended: NLopt's error message, if any
    int evaluations = 0;        // evaluations requested by this run so far
  };

  NloptWorker(const NloptSettings& settings, std::vector<double> x0, unsigned long seed);
  NloptWorker(const NloptWorker&) = delete;
  NloptWorker& operator=(const NloptWorker&) = delete;
  // Stops the run (nlopt_force_stop from inside the objective) and joins the thread.
  ~NloptWorker();

  // Blocks until NLopt asks for a point or the run ends.
  Request next();
  // The cost of the point the last next() returned.
  void answer(double cost);

 private:
  enum class Phase { computing, asking, answered, ended };

  void run(NloptSettings settings, std::vector<double> x0, unsigned long seed);
  static double objective(unsigned n, const double* x, double* grad, void* self);
  double evaluate(unsigned n, const double* x);

  std::mutex mutex_;
  std::condition_variable changed_;
  Phase phase_ = Phase::computing;
  bool stop_ = false;
  std::vector<double> x_;
  double cost_ = 0.0;
  int evaluations_ = 0;
  nlopt_result result_ = NLOPT_SUCCESS;
  std::string message_;
  nlopt_opt opt_ = nullptr;  // touched by the worker thread only
  std::thread thread_;       // last: started after every other member is ready
};

}  // namespace r2r::plugins
