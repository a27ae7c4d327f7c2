#include "r2r/control/measurement_chain.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Core>
#include <unsupported/Eigen/MatrixFunctions>

namespace r2r {

namespace {

void append(std::string* out, const char* name, double value, double identity, const char* unit) {
  if (value == identity) return;
  char b[64];
  std::snprintf(b, sizeof b, "%s%s=%.6g%s%s", out->empty() || out->back() == '(' ? "" : ", ", name, value,
                *unit != '\0' ? " " : "", unit);
  *out += b;
}

}  // namespace

std::string MeasurementChainOptions::text() const {
  std::string out;
  if (current_sensor.active()) {
    std::string s = "current_sensor(";
    const ChainSensorOptions& c = current_sensor;
    append(&s, "gain", c.gain, 1.0, "");
    append(&s, "offset", c.offset, 0.0, "A");
    append(&s, "cutoff", c.cutoff, 0.0, "Hz");
    if (c.cutoff != 0.0) append(&s, "order", c.order, 1.0, "");
    if (c.cutoff != 0.0 && c.order == 2) append(&s, "q", c.q, ChainSensorOptions{}.q, "");
    append(&s, "delay", c.delay, 0.0, "samples");
    out += s + ")";
  }
  if (driver.active()) {
    std::string s = "driver(";
    append(&s, "gain", driver.gain, 1.0, "");
    append(&s, "drop", driver.drop, 0.0, "V");
    append(&s, "lag", driver.lag, 0.0, "s");
    out += (out.empty() ? "" : " ") + s + ")";
  }
  return out.empty() ? "none" : out;
}

MeasurementChain::MeasurementChain(const MeasurementChainOptions& options, const Timeline& timeline,
                                   const SupplyLimits& supply)
    : o_(options), supply_(supply), h_(timeline.dt()) {
  const ChainSensorOptions& s = o_.current_sensor;
  if (s.cutoff > 0.0) {
    // ẋ = A x + B u, y = x[0], with u linear over each period: the exact step from the exponential of the
    // augmented system [x; u; u̇] (first-order hold). Second order: x = [y, ẏ/ω], every entry of A·h of the
    // order of ω h (a well-scaled exponential).
    n_ = s.order == 2 ? 2 : 1;
    const double w = 2.0 * M_PI * s.cutoff;
    const int m = n_ + 2;
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(m, m);
    if (n_ == 1) {
      M(0, 0) = -w, M(0, 1) = w;
    } else {
      M(0, 1) = w;
      M(1, 0) = -w, M(1, 1) = -w / s.q, M(1, 2) = w;
    }
    M(n_, n_ + 1) = 1.0;
    const Eigen::MatrixXd E = (M * h_).exp();
    for (int r = 0; r < n_; ++r) {
      for (int c = 0; c < n_; ++c) phi_[r][c] = E(r, c);
      g0_[r] = E(r, n_);
      g1_[r] = E(r, n_ + 1) / h_;  // per unit rise over the period
    }
  }
  whole_ = static_cast<int>(std::floor(s.delay));
  frac_ = s.delay - whole_;
  if (o_.driver.lag > 0.0) {
    lag_a_ = std::exp(-h_ / o_.driver.lag);
    lag_c_ = o_.driver.lag / h_ * (1.0 - lag_a_);
  }
}

void MeasurementChain::sense(std::span<double> y, bool offset, std::span<const double> jumps) const {
  const ChainSensorOptions& s = o_.current_sensor;
  if (!s.active()) return;
  const std::size_t n = y.size();
  const bool steps = jumps.size() >= n;
  if (n_ > 0 && n > 0) {
    // At rest before t_0: the reading of t_0 is of no current (the filter has not seen any yet).
    double previous = y[0];
    y[0] = 0.0;
    if (n_ == 1) {
      const double a = phi_[0][0], b0 = g0_[0], b1 = g1_[0];
      double x = 0.0;
      for (std::size_t k = 1; k < n; ++k) {
        const double u0 = previous, u1 = steps ? y[k] - jumps[k] : y[k];
        previous = y[k];
        x = a * x + b0 * u0 + b1 * (u1 - u0);
        y[k] = x;
      }
    } else {
      double x0 = 0.0, x1 = 0.0;
      for (std::size_t k = 1; k < n; ++k) {
        const double u0 = previous, rise = (steps ? y[k] - jumps[k] : y[k]) - previous;
        previous = y[k];
        const double n0 = phi_[0][0] * x0 + phi_[0][1] * x1 + g0_[0] * u0 + g1_[0] * rise;
        const double n1 = phi_[1][0] * x0 + phi_[1][1] * x1 + g0_[1] * u0 + g1_[1] * rise;
        x0 = n0, x1 = n1;
        y[k] = x0;
      }
    }
  }
  if (s.gain != 1.0)
    for (double& v : y) v *= s.gain;
  if (s.delay > 0.0) {
    // Backwards, in place: y[k] reads only samples at or before k − whole, not yet overwritten.
    const auto at = [&y](std::ptrdiff_t j) { return j >= 0 ? y[static_cast<std::size_t>(j)] : 0.0; };
    for (std::ptrdiff_t k = static_cast<std::ptrdiff_t>(n) - 1; k >= 0; --k) {
      const std::ptrdiff_t j = k - whole_;
      y[static_cast<std::size_t>(k)] = frac_ == 0.0 ? at(j) : (1.0 - frac_) * at(j) + frac_ * at(j - 1);
    }
  }
  if (offset && s.offset != 0.0)
    for (double& v : y) v += s.offset;
}

int MeasurementChain::precompensate(std::span<const double> v, std::span<const double> i_hat,
                                    std::span<double> command) const {
  const ChainDriverOptions& d = o_.driver;
  int clipped = 0;
  double state = 0.0;  // the lag's output at t_k, V (at rest at t_0)
  const bool lag = lag_c_ > 0.0;
  for (std::size_t k = 0; k < v.size(); ++k) {
    // The lag's mean over [t_k, t_k+1) is x + (state − x)·c for a target x: solve it for v_k.
    double x = lag ? (v[k] - lag_c_ * state) / (1.0 - lag_c_) : v[k];
    const double sign = i_hat[k] > 0.0 ? 1.0 : (i_hat[k] < 0.0 ? -1.0 : 0.0);
    double u = (x + sign * d.drop) / d.gain;
    if (u < supply_.u_min || u > supply_.u_max) {
      u = std::clamp(u, supply_.u_min, supply_.u_max);
      x = d.gain * u - sign * d.drop;
      ++clipped;
    }
    command[k] = u;
    if (lag) state = x + (state - x) * lag_a_;
  }
  return clipped;
}

}  // namespace r2r
