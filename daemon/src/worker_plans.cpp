// The plans the adaptation worker hands to the plant thread (adaptation_worker.hpp): the strategy's answer as
// the next profile, the best θ̂'s profile (the fallback of a late answer and of paused operations) and the safe
// profile of a raised alarm, each in a preallocated slot that the plant thread gives back.
#include <algorithm>
#include <cmath>

#include "adaptation_worker.hpp"
#include "driver_protocol.hpp"
#include "frame_io.hpp"

namespace r2r::daemon {

PlanSlot* AdaptationWorker::free_plan() {
  reclaim();
  if (free_plans_.empty()) return nullptr;
  PlanSlot* p = free_plans_.back();
  free_plans_.pop_back();
  return p;
}

void AdaptationWorker::reclaim() {
  PlanSlot* p = nullptr;
  while (shared_.returned_plans.pop(&p)) free_plans_.push_back(p);
  ExecutorReconfig* r = nullptr;
  while (shared_.returned_reconfigs.pop(&r)) {
    delete r->plant;  // the simulated relay the plant thread swapped out
    delete r;
  }
}

void AdaptationWorker::publish_next(const StrategyRunner::Result& r, double R_hat) {
  PlanSlot* p = free_plan();
  if (p == nullptr) return;  // cannot happen with kPlanSlots; the executor would serve best θ̂ (late)
  p->kind = PlanKind::next;
  PlannedOperation& planned = p->planned;
  const StrategyProblem& problem = strategy_->problem();
  cycle_->begin(shared_.next_operation.load(), &planned);
  bool accepted = false;
  if (r.ask.ok()) {
    accepted = cycle_->accept(problem, r.theta, R_hat, &planned);
  } else {
    plugin_error("ask", r.ask.message, r.ask.code, planned.operation);
    cycle_->reject(problem, "ask failed: " + r.ask.message, R_hat, &planned);
  }
  if (!accepted) cycle_->fall_back(problem, best_ ? &*best_ : nullptr, R_hat, &planned);
  p->reason.set(planned.fallback_reason);
  p->crc = proto::profile_crc(planned.profile.u);
  p->planned_ns = proto::monotonic_ns();
  planned_R_hat_ = R_hat;
  next_published_ = true;
  next_ready_ns_ = p->planned_ns;
  shared_.next_plans.push(p);
  shared_.wake_executor.signal();
}

std::int64_t AdaptationWorker::publish_best() {
  PlanSlot* p = free_plan();
  if (p == nullptr) return 0;
  const StrategyProblem& problem = strategy_->problem();
  const Theta nominal = normalised(problem.theta_nominal, pipeline_.R_hat());
  std::vector<Theta> candidates;
  if (best_) candidates.push_back(normalised(*best_, pipeline_.R_hat()));
  if (cycle_->last_used().all_finite() && cycle_->last_used()(1) != 0.0)
    candidates.push_back(normalised(cycle_->last_used(), pipeline_.R_hat()));
  candidates.push_back(nominal);
  for (const Theta& c : candidates) {
    if (problem.in_bounds(c) && cycle_->controller().compute(c, &p->planned.profile).ok()) {
      cycle_->apply_chain(&p->planned);  // the measurement chain in the model, as every plan has it
      p->kind = PlanKind::best;
      p->planned.asked = p->planned.used = c;
      p->planned.fallback = false;
      p->planned.asked_in_bounds = p->planned.asked_feasible = true;
      p->reason.set("best theta so far (not told to the strategy)");
      p->crc = proto::profile_crc(p->planned.profile.u);
      p->planned_ns = proto::monotonic_ns();
      if (!shared_.best_plans.push(p)) {  // as in publish_safe
        free_plans_.push_back(p);
        return 0;
      }
      shared_.wake_executor.signal();
      return p->planned_ns;
    }
  }
  free_plans_.push_back(p);  // nothing feasible: the executor keeps its previous best
  return 0;
}

void AdaptationWorker::publish_safe() {
  PlanSlot* p = free_plan();
  if (p == nullptr) return;
  // The uncontrolled activation (§2, §5.4): constant rated voltage, no prediction (J is not defined).
  const double u = std::clamp(config_->pull_in.rated_voltage, config_->supply.u_min, config_->supply.u_max);
  Profile& pr = p->planned.profile;
  std::fill(pr.u.begin(), pr.u.end(), u);
  std::fill(pr.u_ff.begin(), pr.u_ff.end(), u);
  std::fill(pr.y1_hat.begin(), pr.y1_hat.end(), std::nan(""));
  std::fill(pr.y2_hat.begin(), pr.y2_hat.end(), std::nan(""));
  std::fill(pr.x3_ref.begin(), pr.x3_ref.end(), std::nan(""));  // no flux reference: a voltage in either actuation
  pr.clipped = 0;
  p->planned.u_coil.clear();  // the rated voltage as it is: the coil's voltage is the driver's (no pre-compensation)
  const Theta nominal = normalised(strategy_->problem().theta_nominal, pipeline_.R_hat());
  p->kind = PlanKind::safe;
  p->planned.asked = p->planned.used = nominal;
  p->planned.fallback = false;
  p->planned.asked_in_bounds = p->planned.asked_feasible = true;
  p->reason.set("safe profile: constant rated voltage (alarm raised)");
  p->crc = proto::profile_crc(pr.u);
  // The plant thread takes the newest and gives the older ones back; while it has not collected them (no
  // driver attached) the ring may be full, and the slot goes back to the pool instead of being lost.
  if (!shared_.safe_plans.push(p)) return free_plans_.push_back(p);
  shared_.wake_executor.signal();
}

}  // namespace r2r::daemon
