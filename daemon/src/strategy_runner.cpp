#include "strategy_runner.hpp"

#include <poll.h>

#include <algorithm>
#include <ctime>

#include "frame_io.hpp"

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
  turn_ = turn;
  started_ = true;
  answer_taken_ = false;
  started_ns_ = proto::monotonic_ns();
  answered_.store(false, std::memory_order_relaxed);
  finished_.store(false, std::memory_order_relaxed);
  {
    // The runner holds this lock only to take a turn, and it is idle now (waiting for one): no wait here.
    std::lock_guard lock(mutex_);
    pending_ = true;
  }
  cv_.notify_one();
}

bool StrategyRunner::wait_for(const std::atomic<bool>& flag, std::int64_t deadline_ns) {
  for (;;) {
    if (flag.load(std::memory_order_acquire)) return true;
    const std::int64_t left = deadline_ns - proto::monotonic_ns();
    if (left <= 0) return false;
    pollfd p{signal_.fd(), POLLIN, 0};
    const timespec t{static_cast<time_t>(left / 1'000'000'000), static_cast<long>(left % 1'000'000'000)};
    if (::ppoll(&p, 1, &t, nullptr) > 0) signal_.drain();  // an older signal, or this one's: look again
  }
}

bool StrategyRunner::wait_answer_until(std::int64_t deadline_ns) {
  return answer_taken_ || wait_for(answered_, deadline_ns);
}

bool StrategyRunner::wait_until(std::int64_t deadline_ns) { return wait_for(finished_, deadline_ns); }

double StrategyRunner::running_s() const {
  return started_ ? static_cast<double>(proto::monotonic_ns() - started_ns_) / 1e9 : 0.0;
}

StrategyRunner::Result StrategyRunner::take_answer() {
  answer_taken_ = true;
  return std::move(result_);
}

StrategyRunner::Saved StrategyRunner::take_saved() {
  started_ = false;
  answer_taken_ = false;
  answered_.store(false, std::memory_order_relaxed);
  finished_.store(false, std::memory_order_relaxed);
  return std::move(saved_);
}

void StrategyRunner::loop() {
  for (;;) {
    {
      // The destructor's quit is seen between turns only.
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [this] { return quit_ || pending_; });
      if (quit_) return;
      pending_ = false;
    }
    // turn_, observation_ and started_ns_ were written before start() released the mutex.
    const Turn t = turn_;
    Result r;
    r.started_ns = started_ns_;
    r.woke_ns = proto::monotonic_ns();
    // The order of one boundary (§7's ask → operate → tell, then the next ask).
    if (t.told != nullptr) {
      r.operation = t.operation;
      r.tell = t.told->tell(observation_);
    }
    r.told_ns = t.told != nullptr ? proto::monotonic_ns() : r.woke_ns;
    r.best = t.planner->best(&r.best_theta, &r.best_cost);
    r.best_ns = proto::monotonic_ns();
    r.ask = t.planner->ask(&r.theta);
    r.asked_ns = proto::monotonic_ns();
    result_ = std::move(r);
    answered_.store(true, std::memory_order_release);
    signal_.signal();
    done_.signal();  // the worker's loop takes a late answer
    // The state after the tell: ask is pure (strategy_abi.h), so saving after it saves the same state, and a
    // restart that loads it asks the θ̂ just answered. Off the capture → profile path.
    Saved s;
    if (t.save)
      s.save = t.planner->save_state(&s.state);
    else
      s.skipped = true;
    s.saved_ns = proto::monotonic_ns();
    saved_ = std::move(s);
    finished_.store(true, std::memory_order_release);
    signal_.signal();
    done_.signal();
  }
}

}  // namespace r2r::daemon
