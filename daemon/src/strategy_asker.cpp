#include "strategy_asker.hpp"

#include <chrono>

#include "frame_io.hpp"
#include "shared.hpp"

namespace r2r::daemon {

StrategyAsker::StrategyAsker(const WakeUp& done) : done_(done), thread_([this] { loop(); }) {}

StrategyAsker::~StrategyAsker() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void StrategyAsker::start(StrategyInstance& strategy) {
  {
    std::lock_guard lock(mutex_);
    strategy_ = &strategy;
    finished_ = false;
    started_ns_ = proto::monotonic_ns();
  }
  cv_.notify_all();
}

bool StrategyAsker::busy() const {
  std::lock_guard lock(mutex_);
  return strategy_ != nullptr;
}

bool StrategyAsker::wait(double seconds) {
  std::unique_lock lock(mutex_);
  return cv_.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return finished_; });
}

double StrategyAsker::running_s() const {
  std::lock_guard lock(mutex_);
  return strategy_ == nullptr ? 0.0 : static_cast<double>(proto::monotonic_ns() - started_ns_) / 1e9;
}

StrategyAsker::Answer StrategyAsker::take() {
  std::lock_guard lock(mutex_);
  strategy_ = nullptr;
  finished_ = false;
  return answer_;
}

void StrategyAsker::loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    // An ask to run is a set strategy_ that has not finished. The destructor's quit is seen between asks only.
    cv_.wait(lock, [this] { return quit_ || (strategy_ != nullptr && !finished_); });
    if (quit_) return;
    StrategyInstance* s = strategy_;
    const std::int64_t t0 = started_ns_;
    lock.unlock();
    Answer a;
    a.status = s->ask(&a.theta);
    a.seconds = static_cast<double>(proto::monotonic_ns() - t0) / 1e9;
    lock.lock();
    answer_ = std::move(a);
    finished_ = true;
    cv_.notify_all();
    done_.signal();
  }
}

}  // namespace r2r::daemon
