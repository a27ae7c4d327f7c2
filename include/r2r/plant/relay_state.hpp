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

// The energy flows of one simulated operation (window and pull-in), integrated by CVODE alongside the states when
// SimOptions::energy_ledger is set (§11.1): input = ΔW_field + copper + eddy + mechanical.
struct EnergyLedger {
  bool valid = false;      // filled by this operation
  double input = 0;        // ∫ u i dt, J
  double copper = 0;       // ∫ R i² dt, J
  double eddy = 0;         // ∫ R_e i_e² dt, i_e = −λ̇/R_e, J
  double mechanical = 0;   // work of the magnetic force on the armature, −∫ ½ λ² ∂R_g/∂z ż dt, J
  double z_end = 0;        // state at the end of the operation, m
  double lambda_end = 0;   // Wb
};

// The ground truth of one simulated operation; the metrics of §6 are computed from it.
struct SimTrace {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> z, v, lambda;      // at the sample instants t_k of the window, m, m/s, Wb
  std::vector<double> i;                 // coil current just after u_k is applied, i(t_k⁺) (noise-free), A
  std::vector<double> u;                 // voltage applied at t_k⁺ (after the driver stage), V
  std::vector<double> lambda_hat;        // flux actuation: the driver's λ̂ at t_k, Wb (empty in voltage actuation)
  std::vector<Impact> impacts;           // every arrival at z_min, window and pull-in phase
  std::vector<double> take_offs;         // departures from z_min beyond the contact resolution, s
  double t_near = kNaN;                  // first time the gap falls below near_gap, s
  bool closed_in_window = false;         // held closed at t_f
  bool closed_at_end = false;            // held closed at the end of the pull-in phase (false: a failure)
  double pull_in_duration = 0;           // time the rated voltage was applied after the window, s
  double t_end = 0;                      // end of the simulated operation, s
  Mode final_mode = Mode::held_open;
  std::int64_t events = 0;               // mode changes and crossings handled (diagnostic)
  EnergyLedger energy;                   // with SimOptions::energy_ledger (CVODE)
  void clear();
  // Clears everything but sizes the per-sample vectors to `samples` without zero-filling what the operation
  // is about to overwrite (every element of z, v, lambda, i, u).
  void start(std::size_t samples);
};

}  // namespace r2r
