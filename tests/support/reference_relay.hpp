// An independent reference for the hybrid relay of §2, written for the tests only: fixed-step RK4 (0.1 µs by
// default) with every event located by bisection on the step length. It shares no code with libr2r's plant
// (only the parameter struct), so agreement with it checks the library's automaton and both its integrators.
// It also does the effects of §11 that act inside an operation's dynamics, written from the case study's
// equations: eddy currents ε, gap curvature κ, and the driver (gain, drop, lag, clipping). The lag is a fourth
// state integrated with the others (libr2r evaluates its closed form instead).
#pragma once

#include <array>
#include <cmath>
#include <vector>

#include "r2r/control/timeline.hpp"
#include "r2r/model/rho.hpp"

namespace r2r::testing {

struct ReferenceResult {
  std::vector<double> z, i;          // at the sample instants
  std::vector<double> impact_t, impact_v;
  std::vector<double> take_offs;
  std::vector<double> leaves_closed;  // instants the armature left the closed stop
  double t_near = NAN;
  bool closed_in_window = false, closed_at_end = false;
};

// The §11 effects the reference does (all off by default: the plant of §2).
struct ReferenceEffects {
  double epsilon = 0.0;  // eddy loop, R/R_e
  double kappa = 0.0;    // gap curvature
  double gain = 1.0, drop = 0.0, lag = 0.0;  // driver: V/V, V, s
  double u_min = -48.0, u_max = 48.0;        // supply, V
};

class ReferenceRelay {
 public:
  ReferenceRelay(const Rho& p, const Timeline& tl, double restitution = 0.0, int steps_per_sample = 100,
                 ReferenceEffects fx = {})
      : p_(p), tl_(tl), e_(restitution), n_(steps_per_sample), fx_(fx) {}

  ReferenceResult run(const std::vector<double>& u, double rated_voltage = 30.0, double max_pull_in = 20e-3) {
    ReferenceResult r;
    y_ = {p_.z_max, 0.0, 0.0, 0.0};
    mode_ = kOpen;
    armed_ = false;
    near_done_ = false;
    t_ = 0;
    target_ = 0.0;
    for (std::size_t k = 0; k < u.size(); ++k) {
      r.z.push_back(y_[0]);
      drive(u[k]);
      r.i.push_back(coil_current(y_));  // just after u_k is applied: i(t_k⁺)
      for (int j = 0; j < n_; ++j) step(tl_.dt() / n_, r);
    }
    r.closed_in_window = mode_ == kClosed;
    for (double t = 0; mode_ != kClosed && t < max_pull_in - 1e-12; t += tl_.dt()) {
      drive(rated_voltage);
      for (int j = 0; j < n_ && mode_ != kClosed; ++j) step(tl_.dt() / n_, r);
    }
    r.closed_at_end = mode_ == kClosed;
    return r;
  }

 private:
  enum Mode { kOpen, kFree, kClosed };
  using Y = std::array<double, 4>;  // z, v, λ, the lag's output (V)

  double gap(const Y& y) const { return mode_ == kFree ? y[0] : (mode_ == kClosed ? p_.z_min : p_.z_max); }
  double r_gap(double z) const { return p_.R_g0 + p_.k_g * z / (1.0 + fx_.kappa * z / p_.z_max); }
  double dr_gap(double z) const {
    const double d = 1.0 + fx_.kappa * z / p_.z_max;
    return p_.k_g / (d * d);
  }
  double current(const Y& y) const {  // magnetizing
    return y[2] * (r_gap(gap(y)) + p_.R_c0 / (1.0 - std::abs(y[2]) / p_.lambda_sat));
  }
  // The driver at a sample instant: the new target from the command and the sign of the current now.
  void drive(double u_cmd) {
    const double i = coil_current(y_);
    const double sign = i > 0 ? 1.0 : (i < 0 ? -1.0 : 0.0);
    target_ = fx_.gain * u_cmd - sign * fx_.drop;
    if (fx_.lag == 0.0) y_[3] = target_;
  }
  double voltage(const Y& y) const { return std::min(std::max(y[3], fx_.u_min), fx_.u_max); }
  double flux_rate(const Y& y) const { return (voltage(y) - p_.R * current(y)) / (1.0 + fx_.epsilon); }
  double coil_current(const Y& y) const { return current(y) + fx_.epsilon / p_.R * flux_rate(y); }
  double force(const Y& y) const {
    return -p_.k_s * (y[0] - p_.z_s) - p_.c * y[1] - 0.5 * dr_gap(y[0]) * y[2] * y[2];
  }
  Y f(const Y& y) const {
    const double di = flux_rate(y);
    const double du = fx_.lag > 0.0 ? (target_ - y[3]) / fx_.lag : 0.0;
    if (mode_ != kFree) return {0.0, 0.0, di, du};
    return {y[1], force(y) / p_.m, di, du};
  }
  Y rk4(const Y& y, double h) const {
    auto add = [](const Y& a, const Y& b, double c) {
      return Y{a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2], a[3] + c * b[3]};
    };
    const Y k1 = f(y), k2 = f(add(y, k1, h / 2)), k3 = f(add(y, k2, h / 2)), k4 = f(add(y, k3, h));
    Y out;
    for (int c = 0; c < 4; ++c) out[c] = y[c] + h / 6 * (k1[c] + 2 * k2[c] + 2 * k3[c] + k4[c]);
    return out;
  }
  // Bisection for the first instant in (0, h] at which `past` becomes true; 60 halvings: ~1e-25 s.
  template <class Past>
  double bisect(const Y& y0, double h, Past past) const {
    double lo = 0, hi = h;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (past(rk4(y0, mid)) ? hi : lo) = mid;
    }
    return hi;
  }

  void step(double h, ReferenceResult& r) {
    double left = h;
    for (int guard = 0; left > 1e-18 && guard < 100; ++guard) {
      const Y y0 = y_;
      const Y y1 = rk4(y0, left);
      // The earliest of the events that happen within this step.
      struct Candidate {
        double tau;
        int kind;
      } best{left, -1};
      auto consider = [&](bool happens, int kind, auto past) {
        if (!happens) return;
        const double tau = bisect(y0, left, past);
        if (tau < best.tau || best.kind < 0) best = {tau, kind};
      };
      if (mode_ == kFree) {
        consider(y1[0] <= p_.z_min, 0, [&](const Y& y) { return y[0] <= p_.z_min; });
        consider(y1[0] >= p_.z_max, 1, [&](const Y& y) { return y[0] >= p_.z_max; });
        consider(armed_ && y1[0] > p_.z_min + 1e-6, 2, [&](const Y& y) { return y[0] > p_.z_min + 1e-6; });
        consider(!near_done_ && y1[0] < p_.z_min + 10e-6, 3, [&](const Y& y) { return y[0] < p_.z_min + 10e-6; });
      } else if (mode_ == kClosed) {
        Y at = y1;
        at[0] = p_.z_min, at[1] = 0;
        consider(force(at) > 0, 4, [&](Y y) { y[0] = p_.z_min, y[1] = 0; return force(y) > 0; });
      } else {
        Y at = y1;
        at[0] = p_.z_max, at[1] = 0;
        consider(force(at) < 0, 4, [&](Y y) { y[0] = p_.z_max, y[1] = 0; return force(y) < 0; });
      }
      y_ = best.kind < 0 ? y1 : rk4(y0, best.tau);
      t_ += best.tau;
      left -= best.tau;
      switch (best.kind) {
        case 0: {  // arrival at the closed stop
          const double speed = std::max(0.0, -y_[1]);
          r.impact_t.push_back(t_);
          r.impact_v.push_back(speed);
          armed_ = true;
          y_[0] = p_.z_min;
          y_[1] = e_ * speed >= 1e-3 ? e_ * speed : 0.0;
          if (y_[1] == 0.0 && force(y_) <= 0) mode_ = kClosed;
          break;
        }
        case 1:
          y_[0] = p_.z_max;
          y_[1] = e_ * y_[1] >= 1e-3 ? -e_ * y_[1] : 0.0;
          if (y_[1] == 0.0 && force(y_) >= 0) mode_ = kOpen;
          break;
        case 2: r.take_offs.push_back(t_), armed_ = false; break;
        case 3: r.t_near = t_, near_done_ = true; break;
        case 4:
          if (mode_ == kClosed) r.leaves_closed.push_back(t_);
          mode_ = kFree, y_[1] = 0.0;
          break;
        default: break;
      }
    }
  }

  Rho p_;
  Timeline tl_;
  double e_;
  int n_;
  ReferenceEffects fx_;
  double target_ = 0.0;  // the driver's output before the lag, V
  Y y_{};
  Mode mode_ = kOpen;
  bool armed_ = false, near_done_ = false;
  double t_ = 0;
};

}  // namespace r2r::testing
