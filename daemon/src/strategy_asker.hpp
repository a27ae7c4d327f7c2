// The strategy's ask, on a thread of its own: a plugin that is slow to answer (or never answers) holds up this
// thread only, while the adaptation worker keeps processing operations and supplying the plant with the best
// θ̂ so far. One ask at a time; while it runs, nobody else may call into the strategy (the ABI allows one
// thread at a time per handle), so the worker keeps what it needs of the strategy (best θ̂) from before.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

#include "r2r/adapt/strategy_instance.hpp"

namespace r2r::daemon {

class WakeUp;

class StrategyAsker {
 public:
  struct Answer {
    StrategyStatus status;
    Theta theta;
    double seconds = 0;  // how long the ask took
  };

  // `done` is signalled when an ask finishes (the worker's wake-up).
  explicit StrategyAsker(const WakeUp& done);
  // Waits for an ask in progress: the plugin's code runs on this thread until it returns.
  ~StrategyAsker();
  StrategyAsker(const StrategyAsker&) = delete;
  StrategyAsker& operator=(const StrategyAsker&) = delete;

  // Starts strategy.ask(). Only when !busy(); `strategy` must outlive the ask and not be used until take().
  void start(StrategyInstance& strategy);
  // Started and not taken yet (running, or finished and waiting for take()).
  bool busy() const;
  // Waits up to `seconds` for the ask to finish; true when it has.
  bool wait(double seconds);
  // Seconds since the running ask started (0 when idle).
  double running_s() const;
  // The finished ask's answer (only after wait() returned true); the asker is idle again.
  Answer take();

 private:
  void loop();

  const WakeUp& done_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  StrategyInstance* strategy_ = nullptr;  // set: an ask to run or running
  bool finished_ = false;
  bool quit_ = false;
  std::int64_t started_ns_ = 0;
  Answer answer_;
  std::thread thread_;  // last: started once everything above is initialised
};

}  // namespace r2r::daemon
