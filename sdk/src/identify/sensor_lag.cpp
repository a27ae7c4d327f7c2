#include "r2r/identify/sensor_lag.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

namespace r2r {

namespace {

// The white noise σ of a smooth sampled signal from its second differences (as the reading model estimates it:
// the median absolute value, 6σ² for white noise), A.
double noise_of(const std::vector<double>& x) {
  if (x.size() < 3) return 0.0;
  std::vector<double> d2;
  for (std::size_t k = 1; k + 1 < x.size(); ++k) d2.push_back(std::abs(x[k + 1] - 2.0 * x[k] + x[k - 1]));
  const auto m = d2.begin() + static_cast<std::ptrdiff_t>(d2.size() / 2);
  std::nth_element(d2.begin(), m, d2.end());
  return 1.4826 * *m / std::sqrt(6.0);
}

}  // namespace

// With λ̂ = ∫ (u − R̂ i_read) dt from the command and the read current: a read current that lags the coil's by δ
// (sensor delay, filter) makes λ̂ exceed λ by R δ i, and a coil voltage that lags the command by τ_u (driver)
// makes it exceed λ by τ_u u; either way i_read ≈ g(λ̂ − δ u) ≈ g(λ̂) − δ g'(λ̂) u. The regressors are then
// λ̂, λ̂/(1 − λ̂/θ6) (θ8, θ5), u − R̂ i (θ10, the eddy loop's λ̇) and −g'(λ̂) u (δ), with g' from the last θ8, θ5:
// least squares, three passes (g' converges at once: θ8, θ5 move by a few % at most).
SensorLag identify_sensor_lag(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                              const Theta& nominal, const Theta& theta, bool eddy, const SensorLagOptions& o) {
  SensorLag out;
  const std::size_t n = std::min(u.size(), i.size());
  const double q = 2.0 * (-nominal(1) * nominal(8) - nominal(3)) / nominal(4);
  if (n < 3 || !(R_hat > 0.0) || !std::isfinite(R_hat) || !(f_s > 0.0) || !(q > 0.0) || !(theta(6) > 0.0)) {
    out.why_not = "no usable capture (too short, no R_hat, no sample rate)";
    return out;
  }
  const double x3 = std::sqrt(q), lo = o.min_flux_share * x3, hi = o.max_flux_share * x3, dt = 1.0 / f_s;
  std::vector<double> lam, cur, rate, volt;
  double lambda = 0.0;
  for (std::size_t k = 0; k + 2 < n; ++k) {
    if (!std::isfinite(u[k]) || !std::isfinite(u[k + 1]) || !std::isfinite(i[k]) || !std::isfinite(i[k + 1])) {
      out.why_not = "a sample of the held-open segment is not finite";
      return out;
    }
    lambda += (u[k] - R_hat * 0.5 * (i[k] + i[k + 1])) * dt;
    if (lambda >= hi) break;
    if (lambda <= lo || !(i[k + 1] > 0.0) || !(lambda < theta(6))) continue;
    lam.push_back(lambda);
    cur.push_back(i[k + 1]);
    rate.push_back(u[k + 1] - R_hat * i[k]);
    volt.push_back(0.5 * (u[k] + u[k + 1]));
  }
  out.samples = static_cast<int>(lam.size());
  const int columns = eddy ? 4 : 3;
  if (out.samples < std::max(o.min_samples, columns + 2)) {
    out.why_not = "too few held-open samples";
    return out;
  }
  const double theta6 = theta(6);
  double theta8 = theta(8), theta5 = theta(5);
  Eigen::MatrixXd A(out.samples, columns);
  const Eigen::Map<const Eigen::VectorXd> b(cur.data(), out.samples);
  Eigen::VectorXd x;
  for (int pass = 0; pass < 3; ++pass) {
    for (int k = 0; k < out.samples; ++k) {
      const double l = lam[static_cast<std::size_t>(k)], s = 1.0 / (1.0 - l / theta6);
      A(k, 0) = l;
      A(k, 1) = l * s;
      A(k, columns - 1) = -(theta8 + theta5 * s * s) * volt[static_cast<std::size_t>(k)];
      if (eddy) A(k, 2) = rate[static_cast<std::size_t>(k)];
    }
    x = A.colPivHouseholderQr().solve(b);
    if (!x.allFinite()) {
      out.why_not = "the held-open fit is singular";
      return out;
    }
    theta8 = x(0), theta5 = x(1);
  }
  const double rms = std::sqrt((b - A * x).squaredNorm() / out.samples);
  out.residual = rms;
  out.noise = noise_of(cur);
  const double sigma = std::max({out.noise, rms, o.noise_floor});
  const Eigen::MatrixXd info = A.transpose() * A;
  const Eigen::MatrixXd cov = info.inverse();
  const double var = cov(columns - 1, columns - 1);
  if (!(var > 0.0) || !std::isfinite(var)) {
    out.why_not = "the held-open fit cannot separate the lag";
    return out;
  }
  out.uncertainty = sigma * std::sqrt(var);
  if (eddy) out.theta10 = x(2);
  if (!(out.uncertainty <= o.max_uncertainty)) {
    out.why_not = eddy ? "not identifiable: the lag trades against the eddy loop's theta10 (1 sigma above the bound)"
                       : "not identifiable: the noise leaves the lag's 1 sigma above the bound";
    return out;
  }
  if (rms > o.max_residual) {
    out.why_not = "not identifiable: the held-open fit does not explain the current (an undescribed driver drop?)";
    return out;
  }
  // A lag well below zero is no sensor's: the current has a share proportional to λ̇ the fit lacks (an eddy
  // loop fitted as θ10 = 0 reads as a negative lag, −44 µs at ε = 0.03), and its value would be wrong.
  const double lag = x(columns - 1);
  if (lag < -std::max(3.0 * out.uncertainty, o.max_uncertainty)) {
    out.why_not = "not identifiable: the fit's lag is negative (a share of the current proportional to the flux "
                  "rate that the model lacks: an eddy loop?)";
    return out;
  }
  out.identifiable = true;
  out.lag = lag;
  return out;
}

}  // namespace r2r
