// The record of one performed operation: the history line, the `operation` event and what `history` returns
// (docs/daemon.md lists the fields). Built by the worker; NaN is written as null.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "operation_slots.hpp"
#include "r2r/adapt/strategy_problem.hpp"
#include "r2r/experiment/metrics.hpp"

namespace r2r::daemon {

struct RecordInput {
  const OpSlot* slot = nullptr;
  const OperationMetrics* metrics = nullptr;
  bool ground_truth = false;        // metrics from the simulator's trace (else only what the capture carries)
  const StrategyProblem* problem = nullptr;
  std::string strategy;             // id
  bool told = false;
  std::string strategy_error;       // "" when ask/tell went fine
  double compute_us = std::nan("");  // capture received → the next operation's profile ready, µs
  double adapt_us = std::nan("");    // the worker's own computing for the operation (waits excluded; its
                                     // metrics come after the next profile, so it can exceed compute_us), µs
  bool alarm = false;
  int consecutive_failures = 0;
  // The consistency verdict after this operation: true/false, or null where it does not run (adequacy.consistency
  // off, or R2R-DM).
  nlohmann::json theta_inconsistent = nullptr;
  bool R_hat_rejected = false;      // the capture's R̂ was implausible: the next operation keeps the previous
  double R_hat_capture = std::nan("");  // Ω, what the capture itself shows of R (NaN: it cannot tell)
  bool R_hat_disputed = false;      // the capture's R̂ disagrees with R_hat_capture (daemon.safety.R_hat_tolerance)
  std::string chain_contradiction;  // how the captures contradict the configured chain ("" when they do not)
  double time = 0;                  // unix time of the capture, s
};

nlohmann::json make_record(const RecordInput& in);

// θ̂_j / θ_nom,j of the adapted components, in the problem's order.
nlohmann::json ratios(const Theta& theta, const StrategyProblem& problem);
nlohmann::json theta_json(const Theta& theta);
nlohmann::json number(double v);  // null for NaN/∞
// θ5, θ6, θ8, θ10 of the consistency verdict (ConsistencyState::deviation, allowed) as {"5": .., "6": .., "8": ..,
// "10": ..}, null where not compared.
nlohmann::json consistency_components(const std::array<double, 4>& v);

}  // namespace r2r::daemon
