#include "r2r/experiment/operation_cycle.hpp"

#include <algorithm>
#include <cmath>

namespace r2r {

OperationCycle::OperationCycle(const Timeline& timeline, const SupplyLimits& supply,
                               const MeasurementChainOptions& chain, Actuation actuation)
    : controller_(timeline, supply),
      chain_(chain, timeline, supply),
      actuation_(actuation),
      precompensate_(actuation == Actuation::voltage && chain.driver.active()) {}

std::span<const double> coil_voltage(const PlannedOperation& planned, const Capture& capture) {
  if (!capture.u.empty()) return capture.u;
  if (!planned.u_coil.empty()) return planned.u_coil;
  return planned.profile.u;
}

void OperationCycle::apply_chain(PlannedOperation* out) const {
  Profile& p = out->profile;
  if (precompensate_) {
    // The flat model's voltage stays what the coil receives; the command is what makes the driver give it.
    out->u_coil.assign(p.u.begin(), p.u.end());
    p.clipped += chain_.precompensate(out->u_coil, p.y2_hat, p.u);
  } else {
    out->u_coil.clear();
  }
  chain_.sense(p.y2_hat);
}

Theta OperationCycle::normalised(const StrategyProblem& problem, Theta theta, double R_hat) {
  // The host owns what the strategy does not adapt: a plugin cannot move θ7 (measured) or a fixed stop.
  // (Not adapted_or_default(): that returns a copy, and this runs twice per operation.)
  static const std::vector<int> defaults_of[2][2] = {
      {default_adapted(Mapping::paper, false), default_adapted(Mapping::paper, true)},
      {default_adapted(Mapping::stops, false), default_adapted(Mapping::stops, true)}};
  const std::vector<int>& adapted =
      !problem.adapted.empty() ? problem.adapted
                               : defaults_of[problem.mapping == Mapping::stops ? 1 : 0][problem.eddy ? 1 : 0];
  for (int j = 1; j <= Theta::kSize; ++j)
    if (std::find(adapted.begin(), adapted.end(), j) == adapted.end()) theta(j) = problem.theta_nominal(j);
  theta(7) = R_hat;
  return theta;
}

PlantFault actuate(Plant& plant, Actuation actuation, const Profile& profile, double R_hat, std::int64_t operation,
                   Capture* out) {
  if (actuation == Actuation::voltage) return plant.execute(profile.u, operation, out);
  return plant.execute(FluxReference{profile.u, profile.x3_ref, R_hat}, operation, out);
}

StrategyStatus OperationCycle::plan(StrategyInstance& strategy, double R_hat, std::int64_t operation,
                                    PlannedOperation* out) {
  const StrategyProblem& problem = strategy.problem();
  begin(operation, out);
  Theta asked;
  const StrategyStatus status = strategy.ask(&asked);
  if (status.ok()) {
    if (accept(problem, asked, R_hat, out)) return status;
  } else {
    reject(problem, "ask failed: " + status.message, R_hat, out);
  }
  Theta best;
  double best_cost = 0.0;
  const bool have_best = strategy.best(&best, &best_cost).ok();
  fall_back(problem, have_best ? &best : nullptr, R_hat, out);
  return status;
}

void OperationCycle::begin(std::int64_t operation, PlannedOperation* out) const {
  out->operation = operation;
  out->fallback = false;
  out->asked_in_bounds = out->asked_feasible = true;
  out->fallback_reason.clear();
}

bool OperationCycle::accept(const StrategyProblem& problem, const Theta& asked, double R_hat,
                            PlannedOperation* out) {
  out->asked = normalised(problem, asked, R_hat);
  int violation = 0;
  if (!problem.in_bounds(out->asked, &violation)) {
    out->asked_in_bounds = false;
    out->fallback_reason = std::string(Theta::names()[static_cast<std::size_t>(violation - 1)]) + " out of bounds";
    return false;
  }
  if (Feasibility f = controller_.compute(out->asked, &out->profile); !f.ok()) {
    out->asked_feasible = false;
    out->fallback_reason = "infeasible: " + f.reason;
    return false;
  }
  apply_chain(out);
  out->used = out->asked;
  set_last_used(out->used);
  return true;
}

void OperationCycle::reject(const StrategyProblem& problem, const std::string& reason, double R_hat,
                            PlannedOperation* out) const {
  out->asked = normalised(problem, problem.theta_nominal, R_hat);
  out->asked_feasible = false;
  out->fallback_reason = reason;
}

void OperationCycle::fall_back(const StrategyProblem& problem, const Theta* best, double R_hat,
                               PlannedOperation* out) {
  // §7: the operation still happens, with the best feasible θ̂ so far.
  out->fallback = true;
  const Theta nominal = normalised(problem, problem.theta_nominal, R_hat);
  const Theta candidates[] = {best != nullptr ? normalised(problem, *best, R_hat) : nominal,
                              have_last_ ? normalised(problem, last_used_, R_hat) : nominal, nominal};
  for (const Theta& c : candidates) {
    if (problem.in_bounds(c) && controller_.compute(c, &out->profile).ok()) {
      apply_chain(out);
      out->used = c;
      set_last_used(c);
      return;
    }
  }
  // Even the nominal model is infeasible with this R̂: nothing can be played; the caller skips the plant.
  out->used = nominal;
  out->profile.clipped = 0;
  out->u_coil.clear();
  std::fill(out->profile.u.begin(), out->profile.u.end(), 0.0);
  std::fill(out->profile.y2_hat.begin(), out->profile.y2_hat.end(), 0.0);
  std::fill(out->profile.x3_ref.begin(), out->profile.x3_ref.end(), 0.0);  // flux actuation: no flux either
  out->fallback_reason += "; no feasible fallback (nominal infeasible)";
}

ClosedDetection read_closed(const PlannedOperation& planned, const Capture& capture, double f_s) {
  const std::span<const double> u = coil_voltage(planned, capture);
  if (!(std::isfinite(capture.R_hat) && capture.R_hat > 0.0)) return {};
  return detect_closed(u, capture.i, capture.R_hat, f_s, planned.used);
}

Observation observation_of(const PlannedOperation& planned, const Capture& capture, const ClosedDetection& closed,
                           double f_s) {
  Observation obs;
  obs.operation = planned.operation;
  obs.theta_asked = planned.asked;
  obs.theta_used = planned.used;
  if (planned.fallback) obs.mark_ask_failed(planned.used, planned.asked_feasible, planned.asked_in_bounds);
  // What the strategy is told about the armature is what a driver could know (§11 item 4).
  obs.closed_known = closed.known;
  obs.closed_in_window = closed.closed;
  obs.failure = capture.failure;
  obs.i = capture.i;
  obs.y2_hat = planned.profile.y2_hat;
  // Under flux actuation the driver's loop formed the voltage: the strategy is told what was applied; with the
  // driver's stages pre-compensated, the voltage the command was made for.
  obs.u = coil_voltage(planned, capture);
  obs.f_s = f_s;
  obs.impact_measured = capture.impact_measured;
  obs.v_c = capture.v_c;
  obs.v_c_first = capture.v_c_first;
  obs.R_hat = capture.R_hat;
  return obs;
}

Observation OperationCycle::observation(const PlannedOperation& planned, const Capture& capture,
                                        const ClosedDetection& closed) const {
  return observation_of(planned, capture, closed, controller_.timeline().f_s);
}

StrategyStatus OperationCycle::observe(StrategyInstance& strategy, const PlannedOperation& planned,
                                       const Capture& capture, const ClosedDetection& closed) {
  return strategy.tell(observation(planned, capture, closed));
}

}  // namespace r2r
