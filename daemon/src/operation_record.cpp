#include "operation_record.hpp"

#include <cmath>

namespace r2r::daemon {

using nlohmann::json;

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json consistency_components(const std::array<double, 4>& v) {
  return {{"5", number(v[0])}, {"6", number(v[1])}, {"8", number(v[2])}, {"10", number(v[3])}};
}

json theta_json(const Theta& theta) {
  json a = json::array();
  for (double v : theta.v) a.push_back(number(v));
  return a;
}

json ratios(const Theta& theta, const StrategyProblem& problem) {
  json a = json::array();
  // The search coordinate x = θ̂/θ_nom (θ10: θ̂10 in units of theta10_scale, §11).
  for (int j : problem.adapted_or_default()) a.push_back(number(theta(j) / problem.scale(j)));
  return a;
}

json make_record(const RecordInput& in) {
  const OpSlot& s = *in.slot;
  const OperationMetrics& m = *in.metrics;
  const Capture& c = s.capture;
  json r;
  r["k"] = s.operation;
  r["time"] = in.time;
  r["kind"] = to_string(s.kind);
  r["strategy"] = in.strategy;
  r["told"] = in.told;
  r["J"] = number(m.J);
  r["v_c"] = number(m.v_c);
  r["v_c_first"] = number(m.v_c_first);
  r["nrmse_z"] = number(m.nrmse_z);
  r["t_c_error"] = number(m.t_c_error);
  r["t_near_error"] = number(m.t_near_error);
  r["impacts"] = in.ground_truth ? json(m.impacts) : json(nullptr);
  r["bounces"] = in.ground_truth ? json(m.bounces) : json(nullptr);
  r["closed"] = in.ground_truth || c.closed_known ? json(m.closed_in_window) : json(nullptr);
  r["closed_read"] = s.closed.known ? json(s.closed.closed) : json(nullptr);  // what r2rd acted on
  // The detector's gap, a fraction of the stroke (null for a driver's own report, which has none).
  r["gap_read"] = s.closed.known && (s.has_truth || !c.closed_known) ? number(s.closed.gap) : json(nullptr);
  r["failure"] = in.ground_truth || c.closed_known ? json(m.failure) : json(nullptr);
  r["pull_in"] = c.pull_in_applied;
  r["clipped"] = m.clipped_samples;
  r["R_hat"] = number(c.R_hat);
  r["R_hat_rejected"] = in.R_hat_rejected;
  r["R_hat_capture"] = number(in.R_hat_capture);
  r["R_hat_disputed"] = in.R_hat_disputed;
  r["chain_contradiction"] = in.chain_contradiction.empty() ? json(nullptr) : json(in.chain_contradiction);
  r["theta"] = theta_json(s.planned.used);
  r["x"] = ratios(s.planned.used, *in.problem);
  r["fallback"] = s.planned.fallback;
  r["fallback_reason"] = std::string(s.reason.view());
  r["asked_in_bounds"] = s.planned.asked_in_bounds;
  r["asked_feasible"] = s.planned.asked_feasible;
  if (s.planned.fallback) r["asked_x"] = ratios(s.planned.asked, *in.problem);
  r["strategy_error"] = in.strategy_error;
  r["attempts"] = s.attempts;
  r["replayed"] = s.replayed;
  r["ground_truth"] = in.ground_truth;
  r["answer_late"] = false;     // the worker sets these once the strategy's turn has ended or the budget passed
  r["strategy_us"] = nullptr;
  r["turn_us"] = nullptr;      // the worker sets it with strategy_us: the turn's pieces
  r["compute_us"] = number(in.compute_us);
  r["adapt_us"] = number(in.adapt_us);
  r["received_us"] = nullptr;  // the worker sets it: capture → the worker started on it
  r["woke_us"] = nullptr;      // the worker sets it: capture → its wake-up (null: it was busy, not asleep)
  r["alarm"] = in.alarm;
  r["consecutive_failures"] = in.consecutive_failures;
  r["theta_inconsistent"] = in.theta_inconsistent;
  return r;
}

}  // namespace r2r::daemon
