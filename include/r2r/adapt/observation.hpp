// What the host tells a strategy after one operation (case study §6, §7); becomes an r2r_observation.
#pragma once

#include <cstdint>
#include <limits>
#include <span>

#include "r2r/model/theta.hpp"

namespace r2r {

struct Observation {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  std::int64_t operation = 0;       // 1-based
  Theta theta_asked;                // exactly what the strategy's ask returned
  Theta theta_used;                 // what the device was actuated with (θ7 = R̂; the fallback point)
  // NaN: the strategy computes its own cost from the data. +∞: the ask failed (out of bounds or infeasible,
  // §7): the strategy must rank the asked point worst. Use mark_ask_failed().
  double forced_cost = kNaN;
  bool fallback = false;            // theta_used ≠ theta_asked
  bool asked_feasible = true;
  bool asked_in_bounds = true;
  bool closed_known = false;        // whether closed_in_window is a measurement
  bool closed_in_window = false;
  bool failure = false;             // not closed at the end of the pull-in phase
  std::span<const double> i;        // sampled current, A (all three spans have the same length)
  std::span<const double> y2_hat;   // predicted current of theta_used, unclipped, A
  std::span<const double> u;        // applied voltage, V
  double f_s = 0.0;                 // Hz
  bool impact_measured = false;     // the plant has an impact sensor
  double v_c = kNaN;                // largest impact speed, m/s; NaN: not measured, or no impact
  double v_c_first = kNaN;          // first impact speed, m/s
  double R_hat = kNaN;              // Ω

  // The asked point could not be used: the operation ran with `used` (the best feasible so far) and the
  // strategy is told +∞ for what it asked (§7).
  void mark_ask_failed(const Theta& used, bool feasible, bool in_bounds) {
    theta_used = used;
    fallback = true;
    asked_feasible = feasible;
    asked_in_bounds = in_bounds;
    forced_cost = kInf;
  }
};

}  // namespace r2r
