// One R2R operation as the case study runs it (§5, §7), split at the plant so that the simulator runner, the
// Monte Carlo and the daemon (whose plant is another process) share it:
//   plan():    ask the strategy, check the ask (finite, bounds, feasibility), fall back to the best feasible θ̂
//              when it fails, compute the profile and the prediction;
//   observe(): build the observation of the capture and tell the strategy (+∞ for a failed ask).
#pragma once

#include <cstdint>
#include <string>

#include "r2r/adapt/strategy_instance.hpp"
#include "r2r/control/closed_detector.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/control/measurement_chain.hpp"
#include "r2r/plant/flux_loop.hpp"
#include "r2r/plant/plant.hpp"

namespace r2r {

// The operation about to be played. Preallocated by the caller; plan() does not allocate once sized.
struct PlannedOperation {
  std::int64_t operation = 0;  // 1-based id
  Theta asked;                 // what the strategy asked, with θ7 = R̂ and non-adapted components nominal
  Theta used;                  // what the profile is computed from
  bool fallback = false;       // used ≠ asked
  bool asked_in_bounds = true;
  bool asked_feasible = true;
  std::string fallback_reason; // why the ask was not used ("" when it was)
  // With a measurement chain in the model (control/measurement_chain.hpp): profile.u is the command played
  // (the driver's stages pre-compensated), profile.y2_hat what the sensor reports of î.
  Profile profile;
  // The voltage the coil is to receive over [t_k, t_k+1) (the flat model's), when it differs from profile.u
  // (the driver's stages pre-compensated); empty: profile.u itself. What the coil was given (coil_voltage()).
  std::vector<double> u_coil;
};

// The voltage the coil was given: the flux loop's (Capture::u) under flux actuation, else the flat model's
// voltage the command was pre-compensated for (PlannedOperation::u_coil), else the profile.
std::span<const double> coil_voltage(const PlannedOperation& planned, const Capture& capture);

// Plays `profile` on `plant` as `actuation` says: its voltage u, or (flux) u as the feedforward u_ff with the
// flux reference x3_ref and R_hat (θ̂7 of the profile) as the driver's R̂.
PlantFault actuate(Plant& plant, Actuation actuation, const Profile& profile, double R_hat, std::int64_t operation,
                   Capture* out);

// Whether the armature is held closed at t_f as a driver without a position sensor can tell (§11 "What a real
// driver can know", docs/strategies.md): the closed detector on the voltage the coil was given (the profile, or
// the flux loop's command), the sampled current and the R̂ measured after this operation's hold, with the θ̂ the
// profile was computed from. Not known when the capture has no R̂ or no current.
ClosedDetection read_closed(const PlannedOperation& planned, const Capture& capture, double f_s);

// What a strategy is told of a played operation (its spans show `planned` and `capture`); `closed` is what the
// host reads of the armature (read_closed(), or a driver's own measurement), never the simulator's truth.
Observation observation_of(const PlannedOperation& planned, const Capture& capture, const ClosedDetection& closed,
                           double f_s);

class OperationCycle {
 public:
  // `chain`: the measurement chain in the model (valid; default: none, the model of §3). `actuation`: under
  // flux actuation the driver's loop closes around its own stages, and only the sensor's are in the model.
  OperationCycle(const Timeline& timeline, const SupplyLimits& supply, const MeasurementChainOptions& chain = {},
                 Actuation actuation = Actuation::voltage);

  // Fills `out` for operation `operation` with θ7 = R_hat. A strategy error in ask is returned (and the
  // operation falls back like a failed ask); a failure of best() falls back to the last θ̂ used.
  StrategyStatus plan(StrategyInstance& strategy, double R_hat, std::int64_t operation, PlannedOperation* out);

  // plan() in pieces, for a host that asks the strategy itself (the daemon asks on another thread):
  // begin() resets `out` for `operation`; accept() checks an asked θ̂ (bounds, feasibility) and computes its
  // profile, false with the reason in `out` when it cannot be played; reject() records an ask that gave no θ̂;
  // fall_back() then plays the first feasible of `best` (may be null), the last θ̂ used and θ_nom (§7).
  void begin(std::int64_t operation, PlannedOperation* out) const;
  bool accept(const StrategyProblem& problem, const Theta& asked, double R_hat, PlannedOperation* out);
  void reject(const StrategyProblem& problem, const std::string& reason, double R_hat, PlannedOperation* out) const;
  void fall_back(const StrategyProblem& problem, const Theta* best, double R_hat, PlannedOperation* out);

  // Tells the strategy what the operation did; `closed` is what the host reads of the armature (read_closed(), or
  // a driver's own measurement), never the simulator's truth.
  StrategyStatus observe(StrategyInstance& strategy, const PlannedOperation& planned, const Capture& capture,
                         const ClosedDetection& closed);
  // What observe() tells (its spans show `planned` and `capture`), for a host that tells on another thread.
  Observation observation(const PlannedOperation& planned, const Capture& capture,
                          const ClosedDetection& closed) const;

  const FlatController& controller() const { return controller_; }
  const MeasurementChain& chain() const { return chain_; }
  // The chain on a profile computed by controller() for `out` (plan() and the fallbacks do it themselves): the
  // command pre-compensated (u_coil kept), ŷ2 sensed.
  void apply_chain(PlannedOperation* out) const;
  Actuation actuation() const { return actuation_; }
  // The θ̂ that fallbacks use when the strategy's best() cannot be had: the last θ̂ actually played.
  const Theta& last_used() const { return last_used_; }
  void set_last_used(const Theta& theta) { last_used_ = theta, have_last_ = true; }

 private:
  // Non-adapted components nominal, θ7 = R̂.
  static Theta normalised(const StrategyProblem& problem, Theta theta, double R_hat);

  FlatController controller_;
  MeasurementChain chain_;
  Actuation actuation_;
  bool precompensate_;
  Theta last_used_{};
  bool have_last_ = false;
};

}  // namespace r2r
