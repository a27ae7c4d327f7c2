// An independent reference for the hybrid relay of §2, written for the tests only: fixed-step RK4 (0.1 µs by
// default) with every event located by bisection on the step length. It shares no code with libr2r's plant
// (only the parameter struct), so agreement with it checks the library's automaton and both its integrators.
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

class ReferenceRelay {
 public:
  ReferenceRelay(const Rho& p, const Timeline& tl, double restitution = 0.0, int steps_per_sample = 100)
      : p_(p), tl_(tl), e_(restitution), n_(steps_per_sample) {}

  ReferenceResult run(const std::vector<double>& u, double rated_voltage = 30.0, double max_pull_in = 20e-3) {
    ReferenceResult r;
    y_ = {p_.z_max, 0.0, 0.0};
    mode_ = kOpen;
    armed_ = false;
    near_done_ = false;
    t_ = 0;
    for (std::size_t k = 0; k < u.size(); ++k) {
      r.z.push_back(y_[0]);
      r.i.push_back(current(y_));
      for (int j = 0; j < n_; ++j) step(u[k], tl_.dt() / n_, r);
    }
    r.closed_in_window = mode_ == kClosed;
    for (double t = 0; mode_ != kClosed && t < max_pull_in - 1e-12; t += tl_.dt())
      for (int j = 0; j < n_ && mode_ != kClosed; ++j) step(rated_voltage, tl_.dt() / n_, r);
    r.closed_at_end = mode_ == kClosed;
    return r;
  }

 private:
  enum Mode { kOpen, kFree, kClosed };
  using Y = std::array<double, 3>;

  double current(const Y& y) const {
    const double z = mode_ == kFree ? y[0] : (mode_ == kClosed ? p_.z_min : p_.z_max);
    return y[2] * (p_.R_g0 + p_.k_g * z + p_.R_c0 / (1.0 - std::abs(y[2]) / p_.lambda_sat));
  }
  double force(const Y& y) const { return -p_.k_s * (y[0] - p_.z_s) - p_.c * y[1] - 0.5 * p_.k_g * y[2] * y[2]; }
  Y f(const Y& y, double u) const {
    const double di = u - p_.R * current(y);
    if (mode_ != kFree) return {0.0, 0.0, di};
    return {y[1], force(y) / p_.m, di};
  }
  Y rk4(const Y& y, double u, double h) const {
    auto add = [](const Y& a, const Y& b, double c) { return Y{a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2]}; };
    const Y k1 = f(y, u), k2 = f(add(y, k1, h / 2), u), k3 = f(add(y, k2, h / 2), u), k4 = f(add(y, k3, h), u);
    return {y[0] + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]), y[1] + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
            y[2] + h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])};
  }
  // Bisection for the first instant in (0, h] at which `past` becomes true; 60 halvings: ~1e-25 s.
  template <class Past>
  double bisect(const Y& y0, double u, double h, Past past) const {
    double lo = 0, hi = h;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (past(rk4(y0, u, mid)) ? hi : lo) = mid;
    }
    return hi;
  }

  void step(double u, double h, ReferenceResult& r) {
    double left = h;
    for (int guard = 0; left > 1e-18 && guard < 100; ++guard) {
      const Y y0 = y_;
      const Y y1 = rk4(y0, u, left);
      // The earliest of the events that happen within this step.
      struct Candidate {
        double tau;
        int kind;
      } best{left, -1};
      auto consider = [&](bool happens, int kind, auto past) {
        if (!happens) return;
        const double tau = bisect(y0, u, left, past);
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
      y_ = best.kind < 0 ? y1 : rk4(y0, u, best.tau);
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
  Y y_{};
  Mode mode_ = kOpen;
  bool armed_ = false, near_done_ = false;
  double t_ = 0;
};

}  // namespace r2r::testing
