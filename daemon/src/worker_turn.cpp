// The strategy's turn as the adaptation worker runs it (adaptation_worker.hpp): started after the operation that
// played its ask, waited for within the budget after that capture (the deadline rule: the answer in time becomes
// the next profile, else the best θ̂'s profile is the fallback and the answer is late), its save_state taken
// after the answer, off the capture → profile path (docs/daemon.md, "The deadline", "The pairing rule").
#include <algorithm>

#include "adaptation_worker.hpp"
#include "frame_io.hpp"

namespace r2r::daemon {

namespace {

// The share of the budget that the worker waits for the strategy's answer before it makes the fallback, the
// best θ̂'s profile (≈ 20 µs): a fast answer's profile is made first, a late one finds the fallback ready.
constexpr double kFallbackAfter = 0.5;

}  // namespace

void AdaptationWorker::begin_turn(const OpSlot* slot, const Observation* observation) {
  if (runner_.busy()) return;  // cannot happen: a turn starts only after the plant played the previous answer
  StrategyInstance* told = nullptr;
  if (slot != nullptr) {
    runner_.set_observation(*observation);
    told = &*strategy_;
    state_.strategy_untold = slot->operation;  // until this turn's save_state
  }
  // A boundary: strategy.select, reset --strategy and a reload take effect now. The strategy that planned the
  // operation just played is told it (its last tell), the new one plans the next.
  bool replaced = false;
  if (!pending_.empty()) {
    if (std::optional<StrategyInstance> next = apply_pending()) {
      replaced = true;
      retired_ = std::move(strategy_);
      strategy_ = std::move(next);
      if (told != nullptr) told = &*retired_;
      best_.reset();  // the old strategy's best is not the new one's (fallbacks: the last θ̂ played)
      first_answer_pending_ = true, before_first_answer_ = 0;
      state_.strategy_untold = 0;  // the new strategy's state does not depend on that tell
    }
  }
  busy_since_ns_ = proto::monotonic_ns();
  // A turn that tells nothing to a strategy that was not replaced does not change its state: no save (unless
  // none was ever made), so that a slow save_state cannot starve the tells (docs/daemon.md, "The pairing rule").
  const bool save = told != nullptr || replaced || state_.strategy_state.empty();
  runner_.start({told, slot != nullptr ? slot->operation : 0, &*strategy_, save});
}

bool AdaptationWorker::wait_for_turn(std::int64_t deadline_ns, bool answer) {
  // In slices, so that a stop is not held up by a long budget (a stop waits for the turn anyway, bounded by
  // daemon.safety.stop_timeout).
  for (;;) {
    const std::int64_t until = std::min(deadline_ns, proto::monotonic_ns() + 250'000'000);
    if (answer ? runner_.wait_answer_until(until) : runner_.wait_until(until)) return true;
    if (proto::monotonic_ns() >= deadline_ns || shared_.stop.load(std::memory_order_acquire)) return false;
  }
}

AdaptationWorker::TurnEnd AdaptationWorker::take_answer() {
  StrategyRunner::Result r = runner_.take_answer();
  busy_since_ns_ = 0;
  retired_.reset();  // its last tell is done
  TurnEnd end;
  end.strategy_us = static_cast<double>(r.asked_ns - r.started_ns) / 1e3;
  end.started_ns = r.started_ns, end.woke_ns = r.woke_ns, end.told_ns = r.told_ns, end.best_ns = r.best_ns;
  end.asked_ns = r.asked_ns;
  last_turn_s_ = end.strategy_us / 1e6;
  max_turn_s_ = std::max(max_turn_s_, last_turn_s_);
  ++(r.operation != 0 ? turns_ : turns_untold_);  // a turn that told nothing is not counted as one that did
  if (first_answer_pending_ && before_first_answer_ > 0)
    event("strategy_waiting", {{"active", false},
                               {"strategy", spec_.id},
                               {"operations", before_first_answer_},
                               {"message", "the strategy answered after " + std::to_string(before_first_answer_) +
                                               " operations played without its answer"}});
  first_answer_pending_ = false;
  if (r.operation != 0 && !r.tell.ok()) {
    plugin_error("tell", r.tell.message, r.tell.code, r.operation);
    end.told = false;
    end.tell_error = r.tell.message;
  }
  if (r.best.ok()) {
    best_ = r.best_theta;
    best_cost_ = r.best_cost;
  } else {
    best_.reset();
    plugin_error("best", r.best.message, r.best.code, state_.operations);
  }
  // Only the strategy's plan: the plant's fallback, the best θ̂'s profile, is the caller's.
  publish_next(r, plan_R_hat_);
  return end;
}

std::int64_t AdaptationWorker::take_saved() {
  StrategyRunner::Saved s = runner_.take_saved();
  if (s.skipped) return s.saved_ns;  // nothing told, nothing changed: the state file holds
  if (s.save.ok()) {
    state_.strategy_state = std::move(s.state);
    state_.strategy_untold = 0;
  } else {
    plugin_error("save_state", s.save.message, s.save.code, state_.operations);
  }
  return s.saved_ns;
}

AdaptationWorker::TurnEnd AdaptationWorker::finish_turn() {
  TurnEnd end;
  if (!runner_.saving()) end = take_answer();
  end.saved_ns = take_saved();
  return end;
}

bool AdaptationWorker::timed_wait(Waits* waits, std::int64_t until_ns, bool answer) {
  const std::int64_t from = proto::monotonic_ns();
  const bool done = wait_for_turn(until_ns, answer);
  waits->seen_ns = proto::monotonic_ns();
  waits->waited_ns += waits->seen_ns - from;
  return done;
}

void AdaptationWorker::await_save_before_turn(const OpSlot& slot, Waits* waits) {
  // This operation played the answer of a turn whose save_state has not ended (it normally ends microseconds
  // after the answer, see await_answer): only an idle runner takes the next turn, so it is waited for within the
  // first part of the budget. If it still runs then, this operation is not told (its measurement is lost to
  // the strategy) and, once the save has ended, the strategy is asked again: its ask is pure, so it asks the
  // θ̂ just played, and the next operation plays and tells it (docs/daemon.md, "The pairing rule").
  const auto budget_ns = static_cast<std::int64_t>(options_.budget * 1e9);
  if (slot.kind == PlayedKind::planned && runner_.saving() &&
      timed_wait(waits, slot.captured_ns + static_cast<std::int64_t>(kFallbackAfter * budget_ns), false))
    take_saved();
}

AdaptationWorker::Answer AdaptationWorker::await_answer(const OpSlot& slot, bool turn, Waits* waits) {
  // The next operation's profile: the strategy's answer if its turn ends within the budget after this capture.
  // The fallback, the best θ̂'s profile with this capture's R̂, is what the plant plays if it needs a profile
  // before the answer comes: made at once when the turn has not answered within the first part of the budget,
  // else after the strategy's plan (off the capture → profile path; paused and later late operations use it).
  const auto budget_ns = static_cast<std::int64_t>(options_.budget * 1e9);
  Answer a;
  a.turn = turn;
  a.deadline_ns = slot.captured_ns + budget_ns;
  const bool early =
      turn && timed_wait(waits, slot.captured_ns + static_cast<std::int64_t>(kFallbackAfter * budget_ns), true);
  const std::int64_t best_ns = early ? 0 : publish_best();
  a.in_time = early || (turn && timed_wait(waits, a.deadline_ns, true));
  a.seen_ns = waits->seen_ns;
  if (a.in_time) a.end = take_answer();
  if (early) publish_best();
  // When the first profile the plant may play for the next operation was ready: the strategy's plan when it
  // came first (or by the deadline), else the best θ̂'s.
  a.ready_ns = best_ns;
  if (a.in_time && (early || next_ready_ns_ <= a.deadline_ns))
    a.ready_ns = next_ready_ns_;
  else if (!turn && next_published_)
    a.ready_ns = slot.captured_ns;  // a late answer's plan was with the plant before this capture
  Counters& n = state_.counters;
  if (turn && !a.in_time) ++n.late_answers;
  if (a.ready_ns > a.deadline_ns) ++n.deadline_missed;  // 0: nothing feasible, the plant keeps its previous best
  return a;
}

}  // namespace r2r::daemon
