#include "r2r/adapt/held_adequacy.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace r2r {

const HeldAdequacyState& HeldAdequacyMonitor::observe(std::int64_t operation, const HeldComparison& comparison,
                                                      const Theta& played, const std::array<double, 3>& held,
                                                      const std::array<double, 3>& spread, bool claims_floor) {
  state_.raised = state_.cleared = false;
  ++seen_;
  state_.last = comparison;
  state_.claims_floor = claims_floor;
  const double factor = options_.held_factor;
  bool dynamics = false;
  if (comparison.known && std::isfinite(comparison.F)) {
    ++state_.judged;
    F_.push_back(comparison.F);
    while (static_cast<int>(F_.size()) > options_.held_run) F_.pop_front();
    state_.dynamics_run = comparison.F > factor ? state_.dynamics_run + 1 : 0;
  }
  if (!F_.empty()) {
    std::vector<double> v(F_.begin(), F_.end());
    const auto m = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), m, v.end());
    state_.F_median = *m;
    // A median of a full window only: a few operations' F decide nothing.
    dynamics = static_cast<int>(F_.size()) >= options_.held_run && state_.F_median > factor;
  }
  // θ̂5, θ̂6, θ̂8 against the held-open identification.
  bool beyond = false, finite = true;
  const std::array<int, 3> j{5, 6, 8};
  for (std::size_t a = 0; a < 3; ++a) {
    const double d = played(j[a]) / held[a] - 1.0;
    const double allow = std::max(options_.held_theta_floor, options_.held_spreads * spread[a] / std::abs(held[a]));
    state_.deviation[a] = d, state_.allowed[a] = allow;
    if (!std::isfinite(d) || std::isnan(allow)) finite = false;
    else if (std::abs(d) > allow) beyond = true;
  }
  const bool compensating = finite && claims_floor && beyond;
  state_.compensation_run = compensating ? state_.compensation_run + 1 : 0;
  const bool compensation = state_.compensation_run >= options_.held_run;
  const bool quiet = comparison.known && !dynamics && !compensating;
  state_.quiet_run = quiet ? state_.quiet_run + 1 : 0;
  if (seen_ <= options_.warmup) return state_;
  if (!state_.unexplained && (dynamics || compensation)) {
    state_.unexplained = state_.raised = true;
    state_.since = operation;
  } else if (state_.unexplained && state_.quiet_run >= options_.held_run &&
             (F_.empty() || state_.F_median <= 0.5 * factor)) {
    state_.unexplained = false;
    state_.cleared = true;
    state_.since = 0;
  }
  // While raised, what holds now (the last of it on the way to clearing).
  if (!state_.unexplained)
    state_.evidence = "";
  else if (dynamics && compensating)
    state_.evidence = "dynamics+compensation";
  else if (dynamics)
    state_.evidence = "dynamics";
  else if (compensating || compensation)
    state_.evidence = "compensation";
  return state_;
}

}  // namespace r2r
