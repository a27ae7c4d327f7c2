// The held-segment check: a model-adequacy verdict the adapted θ̂ cannot silence (docs/strategies.md "Model
// adequacy"). `model_inadequate` (adapt/adequacy.hpp) compares J with J_noise, and a model with more parameters
// (the extended model's θ10) can bring J to the noise floor while the position does not track. The held-open
// samples, where the armature sits at its stop whatever was played, give two pieces of evidence that no choice of
// θ̂ changes:
//   dynamics:     the generic description of voltage → sensed current (identify/held_description.hpp) explains
//                 the held current significantly better than the parametric form: median F over the last
//                 `held_run` judged operations above `held_factor`. The plant has dynamics the model lacks.
//   compensation: while J claims the noise floor (the J alarm quiet, not converging), the strategy's θ̂5, θ̂6,
//                 θ̂8 differ from the held-open identification (the reading model's median) by more than
//                 max(held_theta_floor, held_spreads · its spread) for `held_run` operations in a row: the
//                 strategy explains the current with θ̂ the held current contradicts.
// Raised (`model_unexplained`) on either after `warmup` operations, cleared when neither has held for `held_run`
// operations in a row. Non-finite evidence is never counted.
#pragma once

#include <array>
#include <cstdint>
#include <deque>

#include "r2r/adapt/adequacy.hpp"
#include "r2r/identify/held_description.hpp"
#include "r2r/model/theta.hpp"

namespace r2r {

struct HeldAdequacyState {
  bool unexplained = false;  // the verdict
  bool raised = false;       // set by the last observe() (a transition: journal it once)
  bool cleared = false;
  std::int64_t since = 0;    // operation at which it was raised (0: not raised)
  const char* evidence = "";  // "dynamics", "compensation", "dynamics+compensation" while raised, else ""
  std::int64_t judged = 0;   // operations with a known comparison
  HeldComparison last;       // the last operation's comparison
  double F_median = HeldComparison::kNaN;  // over the last held_run known comparisons
  // θ̂_j/θ_j,held − 1 of the last operation for j = 5, 6, 8, and the allowance it was judged against.
  std::array<double, 3> deviation{HeldComparison::kNaN, HeldComparison::kNaN, HeldComparison::kNaN};
  std::array<double, 3> allowed{HeldComparison::kNaN, HeldComparison::kNaN, HeldComparison::kNaN};
  bool claims_floor = false;  // the J alarm was quiet and not converging on the last operation
  int dynamics_run = 0;       // not used for raising (the median is): operations in a row with F > held_factor
  int compensation_run = 0;   // operations in a row with a θ̂ beyond its allowance while claims_floor
  int quiet_run = 0;          // operations in a row with neither
};

class HeldAdequacyMonitor {
 public:
  explicit HeldAdequacyMonitor(const AdequacyOptions& options) : options_(options) {}
  // One judged operation: its held comparison, the θ̂ its profile was computed from, the reading model's θ5, θ6,
  // θ8 and their spreads (held), whether the J alarm claims the floor (quiet and not converging).
  const HeldAdequacyState& observe(std::int64_t operation, const HeldComparison& comparison, const Theta& played,
                                   const std::array<double, 3>& held, const std::array<double, 3>& spread,
                                   bool claims_floor);
  const HeldAdequacyState& state() const { return state_; }

 private:
  AdequacyOptions options_;
  std::deque<double> F_;
  std::int64_t seen_ = 0;
  HeldAdequacyState state_;
};

}  // namespace r2r
