#include "strategy_runner.hpp"

#include <algorithm>
#include <chrono>

#include "frame_io.hpp"
#include "shared.hpp"

namespace r2r::daemon {

StrategyRunner::StrategyRunner(const WakeUp& done, int samples)
    : done_(done),
      i_(static_cast<std::size_t>(samples)),
      y2_hat_(static_cast<std::size_t>(samples)),
      u_(static_cast<std::size_t>(samples)),
      thread_([this] { loop(); }) {}

StrategyRunner::~StrategyRunner() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void StrategyRunner::set_observation(const Observation& o) {
  // Only while idle: the runner's thread does not read observation_ between turns.
  auto copy = [](std::span<const double> from, std::vector<double>* to) {
    to->assign(from.begin(), from.end());  // same length every operation: reuses the storage
    return std::span<const double>(*to);
  };
  observation_ = o;
  observation_.i = copy(o.i, &i_);
  observation_.y2_hat = copy(o.y2_hat, &y2_hat_);
  observation_.u = copy(o.u, &u_);
}

void StrategyRunner::start(const Turn& turn) {
  {
    std::lock_guard lock(mutex_);
    turn_ = turn;
    started_ = true;
    finished_ = false;
    started_ns_ = proto::monotonic_ns();
  }
  cv_.notify_all();
}

bool StrategyRunner::busy() const {
  std::lock_guard lock(mutex_);
  return started_;
}

bool StrategyRunner::finished() const {
  std::lock_guard lock(mutex_);
  return started_ && finished_;
}

bool StrategyRunner::wait_until(std::int64_t deadline_ns) {
  std::unique_lock lock(mutex_);
  const std::int64_t left = deadline_ns - proto::monotonic_ns();
  if (left <= 0) return finished_;
  // wait_for on the steady clock (CLOCK_MONOTONIC, as monotonic_ns): the deadline is the same instant.
  return cv_.wait_for(lock, std::chrono::nanoseconds(left), [this] { return finished_; });
}

double StrategyRunner::running_s() const {
  std::lock_guard lock(mutex_);
  return started_ ? static_cast<double>(proto::monotonic_ns() - started_ns_) / 1e9 : 0.0;
}

StrategyRunner::Result StrategyRunner::take() {
  std::lock_guard lock(mutex_);
  started_ = false;
  finished_ = false;
  return std::move(result_);
}

void StrategyRunner::loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    // A turn to run is a started one that has not finished. The destructor's quit is seen between turns only.
    cv_.wait(lock, [this] { return quit_ || (started_ && !finished_); });
    if (quit_) return;
    const Turn t = turn_;
    Result r;
    r.started_ns = started_ns_;
    lock.unlock();
    // The order of one boundary (§7's ask → operate → tell, then the next ask): the state saved is the
    // strategy's after its last tell and before its next ask, so a restart that loads it asks the same θ̂.
    if (t.told != nullptr) {
      r.operation = t.operation;
      r.tell = t.told->tell(observation_);
    }
    r.best = t.planner->best(&r.best_theta, &r.best_cost);
    r.save = t.planner->save_state(&r.state);
    r.ask = t.planner->ask(&r.theta);
    r.finished_ns = proto::monotonic_ns();
    lock.lock();
    result_ = std::move(r);
    finished_ = true;
    cv_.notify_all();
    done_.signal();
  }
}

}  // namespace r2r::daemon
