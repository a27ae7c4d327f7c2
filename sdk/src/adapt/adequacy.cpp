#include "r2r/adapt/adequacy.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string_view>
#include <vector>

#include <Eigen/Dense>

namespace r2r {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string num(double x) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}

double pearson(std::span<const double> a, const std::vector<double>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  if (n < 3) return 0.0;
  double ma = 0, mb = 0;
  for (std::size_t k = 0; k < n; ++k) ma += a[k], mb += b[k];
  ma /= static_cast<double>(n), mb /= static_cast<double>(n);
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double da = a[k] - ma, db = b[k] - mb;
    sab += da * db, saa += da * da, sbb += db * db;
  }
  if (!(saa > 0 && sbb > 0)) return 0.0;
  const double r = sab / std::sqrt(saa * sbb);
  return std::isfinite(r) ? r : 0.0;
}

// √ of the share of Σe² that a least-squares fit on the columns of `directions` explains (0..1); 0 when there are
// none or nothing finite. Each column is scaled to unit length first (θ's units differ by orders of magnitude).
double explained_by(const std::vector<double>& e, std::span<const double> directions) {
  const auto n = static_cast<Eigen::Index>(e.size());
  if (n == 0 || directions.empty() || directions.size() % e.size() != 0) return 0.0;
  const Eigen::Index m = static_cast<Eigen::Index>(directions.size() / e.size());
  Eigen::MatrixXd a = Eigen::Map<const Eigen::MatrixXd>(directions.data(), n, m);
  if (!a.allFinite()) return 0.0;
  for (Eigen::Index j = 0; j < m; ++j)
    if (const double norm = a.col(j).norm(); norm > 0.0) a.col(j) /= norm;
  const Eigen::Map<const Eigen::VectorXd> r(e.data(), n);
  const double total = r.squaredNorm();
  if (!(total > 0.0)) return 0.0;
  const Eigen::VectorXd fit = a * a.colPivHouseholderQr().solve(r);
  const double share = fit.squaredNorm() / total;
  return std::isfinite(share) ? std::sqrt(std::min(share, 1.0)) : 0.0;
}

}  // namespace

std::string AdequacyOptions::validate() const {
  std::string out;
  const auto add = [&](const char* key, const std::string& m) { out += std::string(key) + ": " + m + "\n"; };
  if (!(std::isfinite(factor) && factor > 1.0))
    add("factor", "must be > 1 (J above factor x J_noise is inadequate), got " + num(factor));
  if (window < 1) add("window", "must be at least 1 operation, got " + std::to_string(window));
  if (warmup < 0) add("warmup", "must be >= 0 operations, got " + std::to_string(warmup));
  if (!std::isnan(sigma) && !(std::isfinite(sigma) && sigma >= 0.0))
    add("sigma", "must be >= 0 A (or absent: estimated from the pre-flux), got " + num(sigma));
  if (!(std::isfinite(adc_step) && adc_step >= 0.0)) add("adc_step", "must be >= 0 A, got " + num(adc_step));
  if (!(converging_factor > 1.0))
    add("converging_factor", "must be > 1 (J_low falling by more than this over a window is converging; .inf: "
                             "never), got " + num(converging_factor));
  if (!(std::isfinite(numerical_floor) && numerical_floor > 0.0))
    add("numerical_floor", "must be > 0 A^2 s, got " + num(numerical_floor));
  const bool min_ok = std::isfinite(sigma_min) && sigma_min >= 0.0;
  if (!min_ok) add("sigma_min", "must be >= 0 A (the lowest estimated noise used), got " + num(sigma_min));
  if (!(sigma_max > 0.0))
    add("sigma_max", "must be > 0 A (the highest estimated noise used; .inf: no ceiling), got " + num(sigma_max));
  else if (min_ok && sigma_max < sigma_min)
    add("sigma_max", "must be >= sigma_min (" + num(sigma_min) + " A), got " + num(sigma_max));
  if (!(std::isfinite(sigma_jump) && sigma_jump > 1.0))
    add("sigma_jump", "must be > 1 (an estimate this factor from the reference is suspect), got " + num(sigma_jump));
  if (!(std::isfinite(consistency_tolerance) && consistency_tolerance > 0.0))
    add("consistency_tolerance", "must be > 0 (a relative deviation of theta_hat from the held-open model), got " +
                                     num(consistency_tolerance));
  if (!(std::isfinite(consistency_theta10) && consistency_theta10 > 0.0))
    add("consistency_theta10", "must be > 0 S (a deviation of theta_hat10 from the held-open model), got " +
                                   num(consistency_theta10));
  return out;
}

double noise_floor(double sigma, double adc_step, int samples, double f_s) {
  if (!(std::isfinite(sigma) && sigma >= 0.0 && std::isfinite(adc_step) && f_s > 0.0)) return kNaN;
  return (sigma * sigma + adc_step * adc_step / 12.0) * samples / f_s;
}

double hold_floor(std::span<const double> u, double theta10, double R_hat, double f_s) {
  if (!(std::isfinite(theta10) && std::isfinite(R_hat) && f_s > 0.0)) return kNaN;
  if (theta10 == 0.0) return 0.0;
  const double g = theta10 / (1.0 + theta10 * R_hat);  // A/V: the eddy share of the coil current
  double sum = 0.0;
  for (std::size_t k = 1; k < u.size(); ++k) {
    const double e = g * 0.5 * (u[k] - u[k - 1]);
    sum += e * e;
  }
  return std::isfinite(sum) ? sum / f_s : kNaN;
}

double estimate_sigma(std::span<const double> i, int first, int count) {
  if (first < 0 || count < 3 || static_cast<std::size_t>(first + count) > i.size()) return kNaN;
  double sum = 0.0;
  for (int k = first + 1; k + 1 < first + count; ++k) {
    const auto u = static_cast<std::size_t>(k);
    const double d2 = i[u + 1] - 2.0 * i[u] + i[u - 1];
    sum += d2 * d2;
  }
  const double s = std::sqrt(sum / (6.0 * (count - 2)));
  return std::isfinite(s) ? s : kNaN;
}

ResidualStructure residual_structure(std::span<const double> i, std::span<const double> y2_hat,
                                     std::span<const double> u, double R_hat, std::span<const double> directions) {
  ResidualStructure best;
  const std::size_t n = std::min({i.size(), y2_hat.size(), u.size()});
  if (n < 3 || !std::isfinite(R_hat)) return best;
  std::vector<double> e(n);
  for (std::size_t k = 0; k < n; ++k) {
    e[k] = i[k] - y2_hat[k];
    if (!std::isfinite(e[k]) || !std::isfinite(u[k])) return best;
  }
  // Regressors, each the shape one cause adds to the current: the flux rate ẋ3 ≈ u − R̂ î (an eddy loop adds
  // θ10 ẋ3), the prediction itself (a gain error), its rate (a delay or a filter). A constant has no
  // correlation: an offset shows as the residual's mean against its RMS instead.
  std::vector<double> flux(n), current(y2_hat.begin(), y2_hat.begin() + static_cast<std::ptrdiff_t>(n)), rate(n);
  for (std::size_t k = 0; k < n; ++k) {
    flux[k] = u[k] - R_hat * y2_hat[k];
    rate[k] = k + 1 < n ? y2_hat[k + 1] - y2_hat[k] : y2_hat[k] - y2_hat[k - 1];
  }
  const std::span<const double> es(e);
  const std::array<std::pair<const char*, double>, 3> r{{{"flux_rate", pearson(es, flux)},
                                                          {"current", pearson(es, current)},
                                                          {"current_rate", pearson(es, rate)}}};
  for (const auto& [name, c] : r)
    if (std::abs(c) > std::abs(best.correlation)) best = {name, c};
  // An offset: |mean| against the RMS of the residual (1: a pure offset).
  double mean = 0, ms = 0;
  for (double x : e) mean += x, ms += x * x;
  mean /= static_cast<double>(n), ms /= static_cast<double>(n);
  const double offset = ms > 0 ? mean / std::sqrt(ms) : 0.0;
  if (std::isfinite(offset) && std::abs(offset) > std::abs(best.correlation)) best = {"offset", offset};
  // What a change of θ̂ would remove: on an in-class plant whose strategy has not converged, nearly all of it
  // (labelled flux_rate or offset before, which pointed at an eddy loop that was not there).
  if (const double t = explained_by(e, directions); t > std::abs(best.correlation)) best = {"theta", t};
  return best;
}

AdequacyMonitor::AdequacyMonitor(const AdequacyOptions& options, double f_s, int preflux_samples)
    : options_(options), f_s_(f_s), preflux_(preflux_samples) {}

void AdequacyMonitor::update_sigma(std::span<const double> i) {
  if (!std::isnan(options_.sigma)) {
    state_.sigma = options_.sigma;
    return;
  }
  const double s = estimate_sigma(i, 0, std::min<int>(preflux_, static_cast<int>(i.size())));
  if (std::isfinite(s)) sigmas_.push_back(s);
  while (static_cast<int>(sigmas_.size()) > options_.window) sigmas_.pop_front();
  if (sigmas_.empty()) return;
  std::vector<double> v(sigmas_.begin(), sigmas_.end());
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  state_.sigma_estimate = v[v.size() / 2];
  state_.sigma = std::min(std::max(state_.sigma_estimate, options_.sigma_min), options_.sigma_max);
  state_.sigma_estimated = true;
}

void AdequacyMonitor::judge_sigma(int samples) {
  const double est = state_.sigma_estimate;
  if (!state_.sigma_estimated || !std::isfinite(est)) return;
  if (seen_ > options_.warmup && std::isnan(state_.sigma_reference)) state_.sigma_reference = est;
  // A σ whose floor is below the numerical floor does not move J_noise: compare what each makes of the floor.
  const double below = std::sqrt(options_.numerical_floor * f_s_ / std::max(samples, 1));
  const double ratio = std::max(est, below) / std::max(state_.sigma_reference, below);
  const char* reason = "";
  if (est > options_.sigma_max)
    reason = "above sigma_max";
  else if (est < options_.sigma_min)
    reason = "below sigma_min";
  // Hysteresis: a suspect jump is over only once the estimate is back within √sigma_jump of the reference.
  const double jump = state_.sigma_suspect ? std::sqrt(options_.sigma_jump) : options_.sigma_jump;
  if (*reason == '\0' && std::isfinite(ratio) && (ratio > jump || ratio * jump < 1.0))
    reason = "jumped from the reference";
  const bool suspect = *reason != '\0';
  state_.sigma_suspect_raised = suspect && !state_.sigma_suspect;
  state_.sigma_suspect_cleared = !suspect && state_.sigma_suspect;
  state_.sigma_suspect = suspect;
  state_.sigma_reason = reason;
}

const AdequacyState& AdequacyMonitor::observe(std::int64_t operation, double J, std::span<const double> i,
                                              std::span<const double> y2_hat, std::span<const double> u,
                                              double R_hat, double theta10, const ModelDirections& directions) {
  state_.raised = state_.cleared = state_.sigma_suspect_raised = state_.sigma_suspect_cleared = false;
  ++seen_;
  update_sigma(i);
  judge_sigma(static_cast<int>(i.size()));
  // A raised condition is judged with the lower of σ now and σ at its raising: a σ jump alone never clears it.
  if (state_.inadequate && std::isfinite(state_.sigma_at_raise))
    state_.sigma = std::min(state_.sigma, state_.sigma_at_raise);
  const int n = static_cast<int>(i.size());
  // Sensor noise, the integrator's floor and the hold floor are independent errors: their J add.
  const double floor = noise_floor(state_.sigma, options_.adc_step, n, f_s_);
  const double hold = hold_floor(u, theta10, R_hat, f_s_);
  state_.J_noise = std::isfinite(floor) && std::isfinite(hold) ? std::max(floor, options_.numerical_floor) + hold
                                                               : kNaN;

  const bool fresh = std::isfinite(J) && J >= 0.0;
  if (fresh) {
    window_.push_back({operation, J});
    while (static_cast<int>(window_.size()) > options_.window) window_.pop_front();
  }
  if (window_.empty() || !std::isfinite(state_.J_noise)) return state_;  // nothing finite to judge: no change
  const auto low = std::min_element(window_.begin(), window_.end(),
                                    [](const Entry& a, const Entry& b) { return a.J < b.J; });
  state_.J_low = low->J;
  state_.ratio = low->J / state_.J_noise;
  if (fresh) {
    lows_.push_back(low->J);
    while (static_cast<int>(lows_.size()) > options_.window + 1) lows_.pop_front();
  }
  state_.converging = static_cast<int>(lows_.size()) > options_.window && lows_.front() > options_.converging_factor * low->J;
  if (!std::isfinite(state_.ratio) || seen_ <= options_.warmup) return state_;
  // The residual's structure is what the condition reports: computed (800 samples, four regressors) only while
  // it is raised, from an operation at the window's lowest J, so that an adequate model costs nothing here.
  // Raised on a J that has stopped falling, kept (hysteresis) until it is below half the threshold.
  const bool inadequate = state_.inadequate ? state_.ratio >= 0.5 * options_.factor
                                            : state_.ratio > options_.factor && !state_.converging;
  if (inadequate && fresh && (J <= low->J || state_.structure.regressor == std::string_view("none")))
    state_.structure = residual_structure(i, y2_hat, u, R_hat, directions ? directions() : std::vector<double>{});
  if (!state_.inadequate && inadequate) {
    state_.inadequate = state_.raised = true;
    state_.since = operation;
    state_.sigma_at_raise = state_.sigma;
  } else if (state_.inadequate && !inadequate) {
    state_.inadequate = false;
    state_.cleared = true;
    state_.since = 0;
    state_.structure = {};
    state_.sigma_at_raise = kNaN;
  }
  return state_;
}

}  // namespace r2r
