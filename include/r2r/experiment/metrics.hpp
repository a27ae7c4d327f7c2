// The costs and metrics of one operation (case study §6), from the capture, the profile and the ground truth.
#pragma once

#include <limits>
#include <vector>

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

// The θ-independent part of the metrics for one timeline and geometry: z_ref at every window sample, Σ z_ref²
// and t_near,ref. Operation loops (DeviceRun, the Monte Carlo) build it once per device instead of evaluating
// the reference polynomial 800 times and inverting it once per operation; the metrics are bit-identical.
class MetricsReference {
 public:
  MetricsReference(const Timeline& tl, double z_min, double z_max, double near_gap);
  const Timeline& timeline() const { return tl_; }
  const std::vector<double>& z_ref() const { return z_ref_; }  // at t_k, k = 0..samples−1, m
  double z_ref_squared_sum() const { return z_ref_sq_; }        // Σ_k z_ref,k², m²
  double t_near_ref() const { return t_near_ref_; }             // s

 private:
  Timeline tl_;
  std::vector<double> z_ref_;
  double z_ref_sq_ = 0.0;
  double t_near_ref_ = 0.0;
};

// Everything of §6 for one simulated operation. `profile` is the one actually played (its unclipped ŷ2 enters J).
OperationMetrics compute_metrics(const Timeline& tl, const Rho& rho, const ContactOptions& contact,
                                 const Profile& profile, const Capture& capture, const SimTrace& trace);
// The same with the reference precomputed (`ref` must be of the same timeline, stops and near_gap).
OperationMetrics compute_metrics(const MetricsReference& ref, const Profile& profile, const Capture& capture,
                                 const SimTrace& trace);

}  // namespace r2r
