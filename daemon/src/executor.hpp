// The plant thread: the only thread that talks to the plant. It picks what to play for each operation (the
// worker's next plan, else the best θ̂ — flagged late —, the safe profile while the alarm is raised), plays it,
// and hands the capture to the worker. On its path it does not allocate, lock or log: slots are preallocated,
// hand-offs are SpscRings, wake-ups are eventfd writes, and what would be a log line is a PlantEvent in a ring.
// SimExecutor (the built-in simulated relay) and DriverExecutor (a relay driver process over a Unix socket)
// differ in how an operation is triggered and played.
#pragma once

#include <array>
#include <cstdarg>
#include <cstdint>
#include <memory>
#include <vector>

#include <poll.h>

#include "shared.hpp"

namespace r2r::daemon {

class Executor {
 public:
  Executor(Shared& shared, const ExecutorSettings& settings, int samples);
  virtual ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  // The thread's body; returns when Shared::stop is set and nothing is in flight.
  virtual void run() = 0;

 protected:
  // Takes the newest best and safe plans from the worker (returning superseded ones) and free slots back.
  void collect();
  // An operation slot for a new operation id, or the one to retry; nullptr when nothing can be played yet.
  // Sets slot->kind from what was chosen (next: planned; paused; alarm: safe; late: the best θ̂, when the
  // next plan is not ready and the budget after the previous capture has passed). Before the budget has passed
  // it waits for the next plan: nullptr, and the caller waits for the worker's wake-up or deadline_ns().
  OpSlot* serve();
  // Until when serve() waits for the next plan (CLOCK_MONOTONIC ns; 0 when it does not wait).
  std::int64_t deadline_ns() const { return deadline_ns_; }
  // Whether serve() would hold back for the next plan now.
  bool awaiting_next(std::int64_t now_ns) const { return now_ns < deadline_ns_ && !next_ready(); }
  // poll(2) on `fds` until one is ready or CLOCK_MONOTONIC reaches `until_ns` (µs resolution: ppoll).
  static int poll_until(pollfd* fds, nfds_t n, std::int64_t until_ns);
  // The slot to retry is kept until it succeeds (an operation id is played until its capture is accepted).
  void keep_for_retry(OpSlot* slot) { retry_ = slot; }
  // Whether a next plan is ready (without taking it).
  bool next_ready() const { return held_next_ != nullptr || !shared_.next_plans.empty(); }
  // The next plan without taking it (it stays for serve()); nullptr when the worker has none ready.
  const PlanSlot* peek_next();
  // Takes the peeked next plan (after a replayed capture was matched to it).
  void take_next();
  bool have_best() const { return best_ != nullptr; }
  // A slot for an operation that is not served from a plan (a replayed capture); nullptr when none is free.
  OpSlot* free_slot();
  // Gives an unused slot back to the pool.
  void release(OpSlot* slot);
  // Hands a played operation to the worker; counts it once per id.
  void hand_to_worker(OpSlot* slot);
  // Plant event for the supervisor (printf-style; snprintf into a fixed buffer, no allocation).
  void report(PlantEvent::Kind kind, std::int64_t operation, const char* format, ...)
      __attribute__((format(printf, 4, 5)));
  void beat();  // heartbeat for the watchdog
  void begin_audit();  // from now on this thread's allocations are counted (allocation_audit.hpp)
  bool limit_reached() const;
  // Reconfiguration from the worker, applied between operations. Returns the message for the derived class.
  ExecutorReconfig* take_reconfig();
  void give_back(ExecutorReconfig* r);

  Shared& shared_;
  ExecutorSettings settings_;
  const int samples_;
  PlanSlot* best_ = nullptr;
  PlanSlot* safe_ = nullptr;
  PlanSlot* held_next_ = nullptr;  // popped from the ring but not yet played
  OpSlot* retry_ = nullptr;

 private:
  static constexpr std::int64_t kWarmUpOperations = 3;
  std::int64_t handed_ = 0;
  std::int64_t deadline_ns_ = 0;  // the last hand-over's capture time + the budget
  std::vector<std::unique_ptr<OpSlot>> pool_;  // allocated in the constructor (not on the thread's path)
  std::array<OpSlot*, 16> free_{};
  std::size_t free_count_ = 0;
};

}  // namespace r2r::daemon
