// The costs and metrics of one operation (case study §6), from the capture, the profile and the ground truth.
#pragma once

#include <limits>

#include "r2r/control/flat_controller.hpp"
#include "r2r/model/rho.hpp"
#include "r2r/plant/plant.hpp"
#include "r2r/plant/relay_state.hpp"

namespace r2r {

struct OperationMetrics {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double J = kNaN;             // J_IM, A²·s
  double v_c = kNaN;           // largest impact speed (window and pull-in), m/s; NaN: no impact
  double v_c_first = kNaN;     // first impact speed, m/s
  int impacts = 0;             // arrivals at z_min in free motion
  int bounces = 0;             // departures beyond the contact resolution after a contact
  double t_c = kNaN;           // first contact of the final contact sequence, s; NaN: not closed at the end
  double t_c_error = kNaN;     // t_c − t_ref, s
  double t_near_error = kNaN;  // t_near − t_near,ref, s; NaN: never within near_gap
  double nrmse_z = kNaN;       // sqrt(Σ (z − z_ref)² / Σ z_ref²), 1
  bool closed_in_window = false;
  bool failure = false;        // not held closed at the end of the pull-in phase
  int clipped_samples = 0;
  double R_hat = kNaN;         // Ω, from the capture
};

// z_ref at t for stops z_min, z_max: z_max before t_p, z_min after t_ref (§5, §6), m.
double z_reference(const Timeline& tl, double z_min, double z_max, double t);
// The time z_ref falls below z_min + near_gap, s.
double t_near_reference(const Timeline& tl, double z_min, double z_max, double near_gap);

// Everything of §6 for one simulated operation. `profile` is the one actually played (its unclipped ŷ2 enters J).
OperationMetrics compute_metrics(const Timeline& tl, const Rho& rho, const ContactOptions& contact,
                                 const Profile& profile, const Capture& capture, const SimTrace& trace);

}  // namespace r2r
