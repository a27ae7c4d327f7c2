// The consistency verdict `theta_inconsistent` (docs/strategies.md "Model adequacy"): evidence about the model
// that the adapted parameters cannot absorb. The J alarm (adequacy.hpp) asks whether the prediction explains the
// current; a model with more parameters can explain it over the whole window with a θ̂ that is no description
// of the relay (an extra parameter compensating an effect the model lacks), and J then falls to the noise floor
// while the position does not track. The held-open samples (the armature at its open stop, flux rising) are
// explained by θ5, θ6, θ8 and θ10 alone, and the reading model (identify/reading_model.hpp) identifies those
// there, whatever the strategy does. A converged θ̂ whose held-open part contradicts that identification beyond
// its stated spread plus a tolerance explains the current with a θ̂ the held-open segments refute.
//
// Per judged operation: the signed deviation of each adapted component among θ5, θ6, θ8 (relative to the held-open
// value) and θ10 (absolute, S); the verdict looks at the median of each over the last `window` judged operations
// (a strategy's exploring asks move single operations) against allowed_j = spread_j/|θ_held,j| + tolerance
// (θ10: spread + consistency_theta10). It is raised only on a converged strategy: past the warm-up, the J monitor
// not reporting `converging`, and a full window of comparisons; it is cleared (hysteresis) once every median
// is below 0.8 of its allowance. Nothing is compared while the reading model is not trusted (its fit does not
// explain the held-open current): then the verdict stays as it was, and `compared` says so.
//
// It does not apply to a θ̂ that is no model of the current: R2R-DM's is chosen for v_c (the front ends do not
// run it there). A non-finite θ̂ or held-open value is never compared.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <limits>
#include <string_view>
#include <vector>

#include "r2r/adapt/adequacy.hpp"
#include "r2r/model/theta.hpp"

namespace r2r {

// What the held-open segments identify (the reading model's θ5, θ6, θ8, θ10 and their half-widths).
struct HeldOpenModel {
  std::array<double, 4> theta{};   // θ5 (H⁻¹), θ6 (Wb), θ8 (H⁻¹), θ10 (S)
  std::array<double, 4> spread{};  // half-widths, same units
};

struct ConsistencyState {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool inconsistent = false;  // the verdict is raised
  bool raised = false;        // by the last observe() (a transition: journal it once)
  bool cleared = false;
  bool compared = false;      // the last observe() compared θ̂ with a trusted held-open model
  bool converged = false;     // the strategy counted as converged at the last observe()
  // Per component θ5, θ6, θ8, θ10: the window's median deviation (θ5, θ6, θ8 relative; θ10 in S) and its
  // allowance; NaN where the component is not adapted or nothing was compared yet.
  std::array<double, 4> deviation{kNaN, kNaN, kNaN, kNaN};
  std::array<double, 4> allowed{kNaN, kNaN, kNaN, kNaN};
  int worst = 0;              // θ index (5, 6, 8, 10) of the largest deviation against its allowance (0: none)
  double excess = kNaN;       // that largest |deviation|/allowed (> 1: beyond)
  int samples = 0;            // comparisons in the window
  std::int64_t since = 0;     // operation at which it was raised (0: not raised)
};

// Whether a strategy's θ̂ is meant as a model of the current (what the verdict compares): false for R2R-DM
// (`r2r_dm`), whose θ̂ is chosen for v_c.
bool theta_models_current(std::string_view strategy_id);

class ConsistencyMonitor {
 public:
  // `adapted`: the strategy's adapted θ indices (only θ5, θ6, θ8, θ10 among them are compared).
  ConsistencyMonitor(const AdequacyOptions& options, std::vector<int> adapted);
  // One judged operation: the θ̂ its profile was computed from, the held-open model of the operations before
  // (trusted: its fit explained their held-open current) and the J monitor's state after this operation.
  const ConsistencyState& observe(std::int64_t operation, const Theta& played, const HeldOpenModel& held,
                                  bool trusted, const AdequacyState& adequacy, std::int64_t judged_operations);
  const ConsistencyState& state() const { return state_; }
  const AdequacyOptions& options() const { return options_; }

 private:
  AdequacyOptions options_;
  std::array<bool, 4> compare_{};
  std::deque<std::array<double, 4>> window_;  // deviations of the last judged comparisons
  ConsistencyState state_;
};

}  // namespace r2r
