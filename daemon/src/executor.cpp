#include "executor.hpp"

#include <algorithm>
#include <cstdio>

#include "allocation_audit.hpp"
#include "frame_io.hpp"

namespace r2r::daemon {

const char* to_string(PlayedKind k) {
  switch (k) {
    case PlayedKind::planned: return "planned";
    case PlayedKind::late: return "late";
    case PlayedKind::paused: return "paused";
    case PlayedKind::safe: return "safe";
    case PlayedKind::unknown: return "unknown";
  }
  return "?";
}

const char* to_string(PlantEvent::Kind k) {
  switch (k) {
    case PlantEvent::Kind::connected: return "connected";
    case PlantEvent::Kind::disconnected: return "disconnected";
    case PlantEvent::Kind::error: return "error";
    case PlantEvent::Kind::driver_fault: return "driver_fault";
    case PlantEvent::Kind::info: return "info";
  }
  return "?";
}

Executor::Executor(Shared& shared, const ExecutorSettings& settings, int samples)
    : shared_(shared), settings_(settings), samples_(samples) {
  for (std::size_t k = 0; k < free_.size(); ++k) {
    pool_.push_back(std::make_unique<OpSlot>(samples));
    free_[free_count_++] = pool_.back().get();
  }
}

Executor::~Executor() = default;

void Executor::begin_audit() {
  audit_allocations_on_this_thread(true);
  reset_audited_allocations();
}

void Executor::beat() { shared_.heartbeat_ns.store(proto::monotonic_ns(), std::memory_order_relaxed); }

void Executor::collect() {
  PlanSlot* p = nullptr;
  while (shared_.best_plans.pop(&p)) {
    if (best_ != nullptr) shared_.returned_plans.push(best_);
    best_ = p;
  }
  while (shared_.safe_plans.pop(&p)) {
    if (safe_ != nullptr) shared_.returned_plans.push(safe_);
    safe_ = p;
  }
  OpSlot* o = nullptr;
  while (shared_.returned_ops.pop(&o))
    if (free_count_ < free_.size()) free_[free_count_++] = o;
}

OpSlot* Executor::free_slot() {
  collect();
  return free_count_ == 0 ? nullptr : free_[--free_count_];
}

void Executor::release(OpSlot* slot) {
  if (free_count_ < free_.size()) free_[free_count_++] = slot;
}

bool Executor::limit_reached() const {
  const std::int64_t limit = shared_.operation_limit.load(std::memory_order_relaxed);
  return limit >= 0 && shared_.operations_served.load(std::memory_order_relaxed) >= limit;
}

OpSlot* Executor::serve() {
  collect();
  if (retry_ != nullptr) {
    OpSlot* s = retry_;
    retry_ = nullptr;
    ++s->attempts;
    s->served_ns = proto::monotonic_ns();
    return s;
  }
  if (limit_reached()) return nullptr;
  // A slot first: a popped next plan must never be dropped (the strategy waits for its tell).
  if (free_count_ == 0) return nullptr;
  const bool safe = shared_.safe_mode.load(std::memory_order_acquire);
  const bool paused = shared_.paused.load(std::memory_order_acquire);
  const PlanSlot* chosen = nullptr;
  PlayedKind kind = PlayedKind::planned;
  PlanSlot* next = nullptr;
  if (safe && safe_ != nullptr) {
    chosen = safe_, kind = PlayedKind::safe;
  } else if (paused && best_ != nullptr) {
    chosen = best_, kind = PlayedKind::paused;
  } else if (!paused && peek_next() != nullptr) {
    next = held_next_;
    held_next_ = nullptr;
    chosen = next, kind = PlayedKind::planned;
  } else if (!paused && awaiting_next(proto::monotonic_ns())) {
    return nullptr;  // the strategy may still answer within the budget
  } else if (best_ != nullptr) {
    chosen = best_, kind = PlayedKind::late;
  } else {
    return nullptr;
  }
  OpSlot* s = free_[--free_count_];
  copy_plan(*chosen, s);
  if (next != nullptr) shared_.returned_plans.push(next);
  s->kind = kind;
  s->operation = shared_.next_operation.fetch_add(1, std::memory_order_relaxed);
  s->planned.operation = s->operation;
  s->attempts = 1;
  s->replayed = false;
  s->has_truth = false;
  s->served_ns = proto::monotonic_ns();
  return s;
}

const PlanSlot* Executor::peek_next() {
  if (held_next_ == nullptr) shared_.next_plans.pop(&held_next_);
  return held_next_;
}

void Executor::take_next() {
  if (held_next_ != nullptr) shared_.returned_plans.push(held_next_);
  held_next_ = nullptr;
}

void Executor::hand_to_worker(OpSlot* slot) {
  slot->captured_ns = proto::monotonic_ns();
  deadline_ns_ = slot->captured_ns + static_cast<std::int64_t>(settings_.budget * 1e9);
  // The first operations warm up what grows once (the simulator's trace vectors, the socket buffers); from
  // then on every allocation of this thread is counted (status: plant.allocations).
  if (++handed_ == kWarmUpOperations) reset_audited_allocations();
  shared_.operations_served.fetch_add(1, std::memory_order_relaxed);
  ExecutorMessage m;
  m.kind = ExecutorMessage::Kind::operation;
  m.slot = slot;
  // The ring holds 32 and there are 16 slots: a push cannot fail while slots come from this pool.
  shared_.to_worker.push(m);
  shared_.wake_worker.signal();
}

void Executor::report(PlantEvent::Kind kind, std::int64_t operation, const char* format, ...) {
  PlantEvent e;
  e.kind = kind;
  e.operation = operation;
  va_list args;
  va_start(args, format);
  std::vsnprintf(e.text.s.data(), e.text.s.size(), format, args);
  va_end(args);
  if (kind == PlantEvent::Kind::error) shared_.plant_errors.fetch_add(1, std::memory_order_relaxed);
  if (!shared_.plant_events.push(e)) shared_.plant_events_dropped.fetch_add(1, std::memory_order_relaxed);
  shared_.wake_supervisor.signal();
}

int Executor::poll_until(pollfd* fds, nfds_t n, std::int64_t until_ns) {
  const std::int64_t left = std::max<std::int64_t>(0, until_ns - proto::monotonic_ns());
  const timespec t{static_cast<time_t>(left / 1'000'000'000), static_cast<long>(left % 1'000'000'000)};
  return ::ppoll(fds, n, &t, nullptr);
}

ExecutorReconfig* Executor::take_reconfig() {
  ExecutorReconfig* r = nullptr;
  if (!shared_.reconfigs.pop(&r)) return nullptr;
  settings_ = r->settings;
  return r;
}

void Executor::give_back(ExecutorReconfig* r) {
  shared_.returned_reconfigs.push(r);
  shared_.wake_worker.signal();
}

}  // namespace r2r::daemon
