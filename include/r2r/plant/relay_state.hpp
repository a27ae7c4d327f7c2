// The hybrid physical relay of case study §2: modes, contact options and what one operation did.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "r2r/defaults.hpp"

namespace r2r {

enum class Mode { held_open, free, held_closed };
const char* to_string(Mode m);

struct ContactOptions {
  double restitution = defaults::kRestitution;          // e, 1
  double sticking_speed = defaults::kStickingSpeed;     // rebounds slower than this stick, m/s
  double resolution = defaults::kContactResolution;     // departures within this are no take-off, m
  double near_gap = defaults::kNearGap;                 // gap defining t_near, m
  std::string validate() const;
};

// Arrival at z_min in free motion (§2: an impact).
struct Impact {
  double t = 0;      // s
  double speed = 0;  // |v| on arrival, m/s
};

// The ground truth of one simulated operation; the metrics of §6 are computed from it.
struct SimTrace {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> z, v, lambda, i;   // at the sample instants t_k of the window, m, m/s, Wb, A (noise-free)
  std::vector<Impact> impacts;           // every arrival at z_min, window and pull-in phase
  std::vector<double> take_offs;         // departures from z_min beyond the contact resolution, s
  double t_near = kNaN;                  // first time the gap falls below near_gap, s
  bool closed_in_window = false;         // held closed at t_f
  bool closed_at_end = false;            // held closed at the end of the pull-in phase (false: a failure)
  double pull_in_duration = 0;           // time the rated voltage was applied after the window, s
  double t_end = 0;                      // end of the simulated operation, s
  Mode final_mode = Mode::held_open;
  std::int64_t events = 0;               // mode changes and crossings handled (diagnostic)
  void clear();
};

}  // namespace r2r
