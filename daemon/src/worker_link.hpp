// What the adaptation worker and the supervisor exchange (neither is the plant thread, so these are plain
// mutex-protected bounded queues): commands in, records and events out, and a status snapshot for `status`
// and `params`.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon_options.hpp"
#include "r2r/adapt/adequacy.hpp"
#include "r2r/adapt/consistency.hpp"
#include "r2r/adapt/strategy_host.hpp"
#include "shared.hpp"
#include "state_store.hpp"

namespace r2r::daemon {

struct WorkerCommand {
  enum class Kind { select_strategy, reset, reload };
  Kind kind = Kind::reset;
  // select_strategy: a created instance (made on the supervisor so that a bad selection is refused at once)
  std::shared_ptr<std::optional<StrategyInstance>> strategy;
  StrategySpec spec;
  std::string fingerprint, version;
  // reset
  bool reset_strategy = false;
  // reload
  std::shared_ptr<const Config> config;
  DaemonOptions options;
};

struct WorkerOutput {
  enum class Kind {
    record,  // an operation: append to the history, commit the state, ack, publish
    event,   // publish and log
    state,   // the state changed between operations (alarm reset): commit it
  };
  Kind kind = Kind::event;
  std::int64_t operation = 0;
  nlohmann::json body;   // the record, or the event {"event": ..., "data": ...}
  PersistedState state;  // record, state: the state file after this
};

// Bounded: the worker waits when the supervisor is this far behind (persistence is slower than operations).
class OutputQueue {
 public:
  OutputQueue(std::size_t capacity, const WakeUp& wake) : capacity_(capacity), wake_(wake) {}
  void push(WorkerOutput o) {
    std::unique_lock lock(mutex_);
    space_.wait(lock, [this] { return items_.size() < capacity_ || closed_; });
    items_.push_back(std::move(o));
    lock.unlock();
    wake_.signal();
  }
  std::deque<WorkerOutput> take_all() {
    std::deque<WorkerOutput> out;
    {
      // Short: the worker (real time when configured) may wait for this lock; no system call while held.
      std::lock_guard lock(mutex_);
      out.swap(items_);
    }
    space_.notify_all();
    return out;
  }
  void close() {
    std::lock_guard lock(mutex_);
    closed_ = true;
    space_.notify_all();
  }

 private:
  std::size_t capacity_;
  const WakeUp& wake_;
  std::mutex mutex_;
  std::condition_variable space_;
  std::deque<WorkerOutput> items_;
  bool closed_ = false;
};

class CommandQueue {
 public:
  explicit CommandQueue(const WakeUp& wake) : wake_(wake) {}
  // Returns the command's sequence number (1, 2, ...): WorkerStatus::commands_seen reaches it when taken.
  std::int64_t push(WorkerCommand c) {
    std::int64_t seq = 0;
    {
      std::lock_guard lock(mutex_);
      items_.push_back(std::move(c));
      seq = ++pushed_;
    }
    wake_.signal();
    return seq;
  }
  std::deque<WorkerCommand> take_all() {
    std::lock_guard lock(mutex_);
    std::deque<WorkerCommand> out;
    out.swap(items_);
    return out;
  }

 private:
  const WakeUp& wake_;
  std::mutex mutex_;
  std::deque<WorkerCommand> items_;
  std::int64_t pushed_ = 0;
};

// The armature reading's model (docs/strategies.md, "The armature reading"), as status shows it.
struct ReadingStatus {
  bool known = false;    // identified at least once
  bool trusted = false;  // its last fit explains the held-open current: readings can be made
  double residual = 0.0, noise = 0.0;  // of the last fit, A
  double theta5 = 0.0, theta6 = 0.0, theta8 = 0.0, drop = 0.0;  // H⁻¹, Wb, H⁻¹, V
  double spread5 = 0.0, spread6 = 0.0, spread8 = 0.0;           // the uncertainty a reading allows for
};

// The worker's view for `status` and `params`, refreshed after every operation and command.
struct WorkerStatus {
  std::string strategy, strategy_version;
  StrategySpec spec;
  StrategyProblem problem;
  std::optional<Theta> last_used;
  std::optional<Theta> best;
  double best_cost = 0;
  double R_hat = 0;
  bool alarm = false;
  std::string alarm_reason;
  AdequacyState adequacy;            // the model-adequacy condition (§11)
  ConsistencyState consistency;      // the consistency verdict (adequacy.consistency)
  bool consistency_enabled = false;  // it runs (on, and a θ̂ that models the current)
  ReadingStatus reading;             // the armature reading's identified model
  double adequacy_factor = 0;        // its k
  int consecutive_failures = 0;
  Counters counters;
  std::int64_t processed = 0;        // last operation processed by the worker
  std::vector<std::string> pending;  // changes waiting for the next boundary
  std::int64_t commands_seen = 0;    // commands taken from the queue so far
  bool waiting_for_R_hat = false;    // socket plant, first start: no power-up R̂ yet
  nlohmann::json R_hat_dispute;      // the last capture whose R̂ disagreed with what it shows of R (null: none)
  bool R_hat_disputing = false;      // the last capture that could tell disagreed
  double R_hat_tolerance = 0;        // the share allowed (PipelineOptions::R_hat_tolerance)
  double R_capture = 0;              // Ω, what the last capture that could tell showed of R (NaN: none yet)
  double power_up_R_hat = 0;         // Ω, the hello's (or the simulator's) power-up R̂ of the state directory
  std::string chain = "none";        // the measurement chain in the model (MeasurementChainOptions::text())
  std::string chain_sources;         // where each of its values came from: "current_sensor.cutoff=driver ..."
  double sensor_offset = 0, sensor_offset_uncertainty = 0;  // A, identified from the captures (NaN: not yet)
  std::int64_t sensor_offset_samples = 0;
  std::string chain_contradiction;   // the configured chain against the identified ("" when they agree)
  nlohmann::json last_error;         // the strategy's last PluginError (null: none this run)
  // The strategy's turns (tell, best, save_state, ask) this run, against daemon.adaptation.budget.
  double budget_s = 0;
  std::int64_t busy_since_ns = 0;    // the running turn's start, CLOCK_MONOTONIC (0: none runs)
  bool answer_with_plant = false;    // the strategy's latest answer is planned and waits to be played
  std::int64_t turns = 0;             // turns that told the strategy an operation
  std::int64_t turns_untold = 0;      // turns that only asked (the first ask, a re-ask after a late answer)
  double last_turn_s = 0, max_turn_s = 0;
  bool first_answer_pending = false;  // the running strategy has not answered yet
  std::int64_t before_first_answer = 0;  // operations it did not shape (played before its first answer)
};

// The lock guards a pointer swap only: the worker (real time when configured) sets the status after every
// operation and must not wait while the supervisor copies a whole status (allocating) under the lock.
class StatusBoard {
 public:
  void set(WorkerStatus s) {
    auto next = std::make_shared<const WorkerStatus>(std::move(s));
    {
      std::lock_guard lock(mutex_);
      status_.swap(next);
    }
    // `next` (the previous status) is freed here, outside the lock, unless a reader still holds it.
  }
  WorkerStatus get() const {
    std::shared_ptr<const WorkerStatus> s;
    {
      std::lock_guard lock(mutex_);
      s = status_;
    }
    return *s;
  }

 private:
  mutable std::mutex mutex_;
  std::shared_ptr<const WorkerStatus> status_ = std::make_shared<const WorkerStatus>();
};

}  // namespace r2r::daemon
