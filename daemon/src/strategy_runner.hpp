// The strategy's calls, on a thread of their own: a plugin that is slow to answer (ceres' first fits take tens
// of milliseconds) or never answers holds up this thread only, while the adaptation worker keeps the plant
// supplied (the best θ̂ so far when the answer is not there by the deadline, docs/daemon.md, "The deadline").
//
// One *turn* per operation boundary, in this order: tell the strategy the operation that played its ask (when
// there is one), then best and ask of the strategy that plans next (the same one, or the one a strategy change
// selected): that is the *answer*, which the worker takes at once; then save_state of the planner, off the
// capture → profile path. The ABI makes ask a pure function of the state, so the state saved after the ask is
// the one after the tell: loaded after a restart, its ask is bitwise the one just answered (docs/daemon.md,
// "Persistence"). One turn at a time; while it runs nobody else calls into either strategy (the ABI allows one
// thread at a time per handle), so the worker keeps what it needs of the strategy (its best θ̂, its saved
// state) from the previous turn's result.
//
// The worker never waits for a lock this thread may hold: under real time the worker runs SCHED_FIFO and this
// thread does not, and a preempted holder would hold the worker up (priority inversion). The answer and the
// save are atomic flags (release: the result is written first) and an eventfd the worker polls until its
// deadline; the mutex only hands a new turn to this thread, which holds it just to take the turn.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "r2r/adapt/strategy_instance.hpp"
#include "shared.hpp"

namespace r2r::daemon {

class StrategyRunner {
 public:
  struct Turn {
    StrategyInstance* told = nullptr;      // tell this strategy the observation (null: nothing to tell)
    std::int64_t operation = 0;            // the operation told (0: none)
    StrategyInstance* planner = nullptr;   // best, save_state and ask of this one
    // save_state after the answer. A turn that told nothing and kept the strategy leaves its state as the last
    // save left it (ask is pure), so it skips the save: a save slower than the operations then cannot keep every
    // turn from telling.
    bool save = true;
  };
  // The answer: what tell, best and ask said.
  struct Result {
    std::int64_t operation = 0;            // the operation told (0: none)
    StrategyStatus tell;                   // ok when nothing was told
    StrategyStatus best;
    Theta best_theta;
    double best_cost = 0;
    StrategyStatus ask;
    Theta theta;                           // the ask's θ̂ (when ask is ok)
    // CLOCK_MONOTONIC: start() was called, this thread took the turn, then each call ended (told_ns = woke_ns
    // when nothing was told); asked_ns is the answer's. What the records' turn_us splits.
    std::int64_t started_ns = 0, woke_ns = 0, told_ns = 0, best_ns = 0, asked_ns = 0;
  };
  // The planner's state, saved after the answer.
  struct Saved {
    StrategyStatus save;
    std::string state;                     // save_state's bytes (when save is ok)
    std::int64_t saved_ns = 0;             // CLOCK_MONOTONIC
    bool skipped = false;                  // the turn did not save (Turn::save): the last saved state holds
  };

  // `done` is signalled when a turn finishes (the worker's wake-up); `samples` sizes the observation buffers.
  StrategyRunner(const WakeUp& done, int samples);
  // Waits for a turn in progress: the plugin's code runs on this thread until it returns.
  ~StrategyRunner();
  StrategyRunner(const StrategyRunner&) = delete;
  StrategyRunner& operator=(const StrategyRunner&) = delete;

  // The worker's side; one thread (the worker) calls all of these.
  // Only when !busy(): the observation to tell next. Its arrays are copied into this runner's buffers (same
  // length as `samples`: no allocation), so the caller's may be reused at once.
  void set_observation(const Observation& observation);
  // Starts a turn. Only when !busy(); the strategies must outlive it and not be used until take().
  void start(const Turn& turn);
  // Started and its save not taken yet (running, saving, or finished and waiting for take_saved()).
  bool busy() const { return started_; }
  // The answer is there and not taken yet.
  bool answered() const { return started_ && !answer_taken_ && answered_.load(std::memory_order_acquire); }
  // The answer was taken; the save is running or waiting for take_saved().
  bool saving() const { return started_ && answer_taken_; }
  // The whole turn, the save included, has ended.
  bool finished() const { return started_ && finished_.load(std::memory_order_acquire); }
  // Wait until the answer is there (or was taken) / the whole turn has ended, or CLOCK_MONOTONIC reaches
  // `deadline_ns`; true when it is.
  bool wait_answer_until(std::int64_t deadline_ns);
  bool wait_until(std::int64_t deadline_ns);
  // Seconds since the running turn started (0 when idle).
  double running_s() const;
  // The answer (only when answered()); the runner is saving() then.
  Result take_answer();
  // The save (only when finished(), the answer taken); the runner is idle again.
  Saved take_saved();

 private:
  void loop();
  bool wait_for(const std::atomic<bool>& flag, std::int64_t deadline_ns);

  const WakeUp& done_;
  WakeUp signal_;                   // signalled with answered_ and finished_: what the waits poll
  // The worker's alone.
  bool started_ = false;            // a turn to run or running (until take_saved())
  bool answer_taken_ = false;
  std::int64_t started_ns_ = 0;
  Turn turn_;                       // written before start(), read by this thread after it
  Observation observation_;
  std::vector<double> i_, y2_hat_, u_;  // what observation_'s spans show
  // Written by this thread before answered_ / finished_ is set; read by the worker once it is.
  Result result_;
  Saved saved_;
  std::atomic<bool> answered_{false};
  std::atomic<bool> finished_{false};
  // Hands a turn over (and the destructor's quit).
  std::mutex mutex_;
  std::condition_variable cv_;
  bool pending_ = false;
  bool quit_ = false;
  std::thread thread_;  // last: started once everything above is initialised
};

}  // namespace r2r::daemon
