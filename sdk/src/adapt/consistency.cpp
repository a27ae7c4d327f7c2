#include "r2r/adapt/consistency.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "../median.hpp"

namespace r2r {

namespace {

constexpr std::array<int, 4> kIndex{5, 6, 8, Theta::kEddy};
constexpr double kClearShare = 0.8;  // cleared once every median is below this share of its allowance

}  // namespace

bool theta_models_current(std::string_view strategy_id) { return strategy_id != "r2r_dm"; }

ConsistencyMonitor::ConsistencyMonitor(const AdequacyOptions& options, std::vector<int> adapted)
    : options_(options) {
  for (std::size_t j = 0; j < kIndex.size(); ++j)
    compare_[j] = std::find(adapted.begin(), adapted.end(), kIndex[j]) != adapted.end();
}

const ConsistencyState& ConsistencyMonitor::observe(std::int64_t operation, const Theta& played,
                                                    const HeldOpenModel& held, bool trusted,
                                                    const AdequacyState& adequacy, std::int64_t judged_operations) {
  state_.raised = state_.cleared = false;
  state_.compared = false;
  // Converged: past the warm-up, with a finite J ratio that is no longer falling ("not converged" is the J
  // monitor's verdict, and this one waits for it to be over).
  state_.converged = judged_operations > options_.warmup && std::isfinite(adequacy.ratio) && !adequacy.converging;
  if (!trusted) return state_;
  std::array<double, 4> d{ConsistencyState::kNaN, ConsistencyState::kNaN, ConsistencyState::kNaN,
                          ConsistencyState::kNaN};
  for (std::size_t j = 0; j < kIndex.size(); ++j) {
    if (!compare_[j]) continue;
    const double hat = played(kIndex[j]), ref = held.theta[j];
    if (!std::isfinite(hat) || !std::isfinite(ref)) return state_;
    const bool relative = kIndex[j] != Theta::kEddy;
    if (relative && ref == 0.0) return state_;
    d[j] = relative ? (hat - ref) / std::abs(ref) : hat - ref;
  }
  state_.compared = true;
  window_.push_back(d);
  while (static_cast<int>(window_.size()) > options_.window) window_.pop_front();
  state_.samples = static_cast<int>(window_.size());
  state_.worst = 0;
  state_.excess = ConsistencyState::kNaN;
  for (std::size_t j = 0; j < kIndex.size(); ++j) {
    if (!compare_[j]) continue;
    std::vector<double> v;
    v.reserve(window_.size());
    for (const auto& e : window_) v.push_back(e[j]);
    state_.deviation[j] = median(std::move(v));
    const bool relative = kIndex[j] != Theta::kEddy;
    const double spread = std::isfinite(held.spread[j]) ? std::abs(held.spread[j]) : 0.0;
    state_.allowed[j] = relative ? spread / std::abs(held.theta[j]) + options_.consistency_tolerance
                                 : spread + options_.consistency_theta10;
    const double share = std::abs(state_.deviation[j]) / state_.allowed[j];
    if (std::isfinite(share) && !(share <= state_.excess)) state_.excess = share, state_.worst = kIndex[j];
  }
  if (!std::isfinite(state_.excess)) return state_;
  const bool full = state_.samples >= options_.window;
  if (!state_.inconsistent && full && state_.converged && state_.excess > 1.0) {
    state_.inconsistent = state_.raised = true;
    state_.since = operation;
  } else if (state_.inconsistent && state_.excess < kClearShare) {
    state_.inconsistent = false;
    state_.cleared = true;
    state_.since = 0;
  }
  return state_;
}

}  // namespace r2r
