#include "nlopt_worker.hpp"

#include <cmath>
#include <exception>
#include <utility>

namespace r2r::plugins {

NloptWorker::NloptWorker(const NloptSettings& settings, std::vector<double> x0, unsigned long seed)
    : thread_(&NloptWorker::run, this, settings, std::move(x0), seed) {}

NloptWorker::~NloptWorker() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();
}

NloptWorker::Request NloptWorker::next() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return phase_ == Phase::asking || phase_ == Phase::ended; });
  Request r;
  r.ended = phase_ == Phase::ended;
  r.evaluations = evaluations_;
  if (r.ended) {
    r.result = result_;
    r.message = message_;
  } else {
    r.x = x_;
  }
  return r;
}

void NloptWorker::answer(double cost) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (phase_ != Phase::asking) return;  // the run ended meanwhile; nothing is waiting for a cost
    cost_ = cost;
    phase_ = Phase::answered;
  }
  changed_.notify_all();
}

double NloptWorker::objective(unsigned n, const double* x, double* /*grad: derivative-free only*/, void* self) {
  return static_cast<NloptWorker*>(self)->evaluate(n, x);
}

double NloptWorker::evaluate(unsigned n, const double* x) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!stop_) {
    x_.assign(x, x + n);
    ++evaluations_;
    phase_ = Phase::asking;
    changed_.notify_all();
    changed_.wait(lock, [&] { return phase_ == Phase::answered || stop_; });
  }
  if (stop_) {
    // Destroying the strategy: make nlopt_optimize return at once rather than finish its run.
    nlopt_force_stop(opt_);
    return HUGE_VAL;
  }
  phase_ = Phase::computing;
  return cost_;
}

void NloptWorker::run(NloptSettings s, std::vector<double> x0, unsigned long seed) {
  nlopt_result result = NLOPT_FAILURE;
  std::string message;
  try {
    // NLopt's generator is per thread: seeding here makes a run reproducible whatever other runs do.
    nlopt_srand(seed);
    opt_ = nlopt_create(s.algorithm, static_cast<unsigned>(x0.size()));
    if (opt_ == nullptr) {
      result = NLOPT_OUT_OF_MEMORY;
      message = "nlopt_create failed";
    } else {
      nlopt_set_lower_bounds(opt_, s.lower.data());
      nlopt_set_upper_bounds(opt_, s.upper.data());
      nlopt_set_min_objective(opt_, &NloptWorker::objective, this);
      nlopt_set_xtol_rel(opt_, s.xtol_rel);
      nlopt_set_ftol_rel(opt_, s.ftol_rel);
      nlopt_set_maxeval(opt_, s.max_evaluations);
      nlopt_set_initial_step(opt_, s.initial_steps.data());
      double f = 0.0;
      result = nlopt_optimize(opt_, x0.data(), &f);
      if (const char* e = nlopt_get_errmsg(opt_)) message = e;
      nlopt_destroy(opt_);
      opt_ = nullptr;
    }
  } catch (const std::exception& e) {  // allocation inside std::vector; NLopt itself does not throw
    result = NLOPT_FAILURE;
    message = e.what();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    result_ = result;
    message_ = message;
    phase_ = Phase::ended;
  }
  changed_.notify_all();
}

}  // namespace r2r::plugins
