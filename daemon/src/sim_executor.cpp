#include "sim_executor.hpp"

#include <poll.h>

#include <algorithm>
#include <cmath>

#include "daemon_options.hpp"
#include "frame_io.hpp"
#include "r2r/experiment/operation_cycle.hpp"

namespace r2r::daemon {

SimExecutor::SimExecutor(Shared& shared, const ExecutorSettings& settings, int samples,
                         std::unique_ptr<SimulatedRelay> plant)
    : Executor(shared, settings, samples), plant_(std::move(plant)) {}

SimExecutor::~SimExecutor() = default;

bool SimExecutor::due(std::int64_t now_ns) const {
  if (retry_ != nullptr) return true;
  if (shared_.paused.load(std::memory_order_acquire) || limit_reached()) return false;
  // Never further ahead of the disk than a driver may be (a full or read-only state directory stops the acks).
  if (last_handed_ - shared_.last_durable.load(std::memory_order_acquire) >= settings_.max_unacked) return false;
  const auto trigger = static_cast<Trigger>(settings_.trigger);
  if (trigger == Trigger::periodic) return now_ns >= next_tick_ns_;
  if (trigger == Trigger::manual && shared_.operate_requests.load(std::memory_order_acquire) <= 0) return false;
  // Back to back (continuous, or a burst of `operate`): wait for the previous record to be durable and the
  // next profile to be ready, or the budget after the previous capture to pass (then the best θ̂ is played).
  if (shared_.last_durable.load(std::memory_order_acquire) < last_handed_) return false;
  if (shared_.safe_mode.load(std::memory_order_acquire) && safe_ != nullptr) return true;
  return next_ready() || (have_best() && !awaiting_next(now_ns));
}

bool SimExecutor::play(OpSlot* s) {
  // As r2r-sim plays it (operation_cycle.hpp): flux actuation plays the flux reference through the simulated
  // driver's loop with θ̂7 as its R̂. The safe profile is a constant voltage in either mode.
  const Actuation a = settings_.flux_actuation && s->kind != PlayedKind::safe ? Actuation::flux : Actuation::voltage;
  const PlantFault f = actuate(*plant_, a, s->planned.profile, s->planned.used(7), s->operation, &s->capture);
  if (!f.ok) {
    report(PlantEvent::Kind::error, s->operation, "simulator: %s", f.reason.c_str());
    return false;
  }
  // Copy-assignment into vectors that already have the capacity (after the first operations) does not
  // allocate; the simulator itself is the physics stand-in, not part of a real plant thread's path.
  s->truth = plant_->trace();
  s->truth_rho = plant_->rho();
  s->has_truth = true;
  for (double i : s->capture.i)
    if (!std::isfinite(i)) {
      report(PlantEvent::Kind::error, s->operation, "simulator returned a non-finite current");
      return false;
    }
  return true;
}

void SimExecutor::apply_reconfig() {
  ExecutorReconfig* r = take_reconfig();
  if (r == nullptr) return;
  if (r->plant != nullptr) {
    SimulatedRelay* fresh = r->plant;
    r->plant = plant_.release();  // the worker frees the old one
    plant_.reset(fresh);
  }
  next_tick_ns_ = proto::monotonic_ns();
  give_back(r);
}

void SimExecutor::run() {
  begin_audit();
  next_tick_ns_ = proto::monotonic_ns();
  for (;;) {
    beat();
    Ack a;
    while (shared_.acks.pop(&a)) {
    }
    apply_reconfig();
    if (shared_.stop.load(std::memory_order_acquire)) break;

    // The worker's newest best and safe plans first: due() asks whether there is one to play (before the
    // strategy's first answer the best θ̂'s plan is all there is).
    collect();
    const std::int64_t now = proto::monotonic_ns();
    const auto trigger = static_cast<Trigger>(settings_.trigger);
    bool starved = false;  // due, but nothing to play yet (the worker's first plan): wait for its wake-up
    if (due(now)) {
      if (OpSlot* s = serve()) {
        shared_.in_flight.store(s->operation, std::memory_order_relaxed);
        if (play(s)) {
          if (trigger == Trigger::manual && s->attempts == 1) shared_.operate_requests.fetch_sub(1);
          last_handed_ = s->operation;
          hand_to_worker(s);
        } else {
          keep_for_retry(s);
        }
        shared_.in_flight.store(0, std::memory_order_relaxed);
        if (trigger == Trigger::periodic) {
          const auto period = static_cast<std::int64_t>(1e9 / settings_.rate);
          next_tick_ns_ += period;
          if (next_tick_ns_ < now) next_tick_ns_ = now + period;  // fell behind: no burst to catch up
        }
        continue;
      }
      starved = true;
    }
    // Wake up for the worker (an eventfd write), for the next tick, or when the budget after the last capture
    // ends (the best θ̂ is played then); at the latest after 250 ms for the heartbeat.
    const std::int64_t t = proto::monotonic_ns();
    std::int64_t until = t + 250'000'000;
    if (trigger == Trigger::periodic && !shared_.paused.load() && !starved) until = std::min(until, next_tick_ns_);
    if (awaiting_next(t)) until = std::min(until, deadline_ns());
    pollfd p{shared_.wake_executor.fd(), POLLIN, 0};
    if (poll_until(&p, 1, until) > 0) shared_.wake_executor.drain();
  }
  shared_.executor_done.store(true);
  shared_.wake_supervisor.signal();
  shared_.wake_worker.signal();
}

}  // namespace r2r::daemon
