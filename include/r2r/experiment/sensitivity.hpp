// The sensitivity table of case study §9, at θ̂ = θ = θ_nom:
//   S_j^Y = θ_j² Σ_k (∂Y_k/∂θ̂_j)² / f_s, normalised by the largest over j,
// for Y = ŷ2 (the predicted current: analytic, FlatController::sensitivity) and Y = y1 (the hybrid plant's response
// to u_ff(θ̂): y1 = x1 = R_g0 + k_g z of the true nominal device, by central differences with relative step
// 1e-4, checked against steps 1e-3 and 1e-5). It says which θ̂_j the cost can see (ŷ2) and which ones move the
// armature (y1): a parameter the current cannot see cannot converge, one that does not move y1 need not.
//
// At θ_nom the armature lands softly, i.e. it grazes the stop: z(θ̂) is not differentiable at the touch-down (a
// perturbation δ moves the first contact by a fractional power of δ), so the whole-window S^y1 depends on the
// step. The table therefore also gives S^y1 over the free flight, the samples before the earliest first contact
// of every run of that j, where the central differences converge; both are checked against the other steps.
#pragma once

#include <string>
#include <vector>

#include "r2r/config/config.hpp"

namespace r2r {

inline constexpr double kSensitivityStep = 1e-4;                 // relative central-difference step for y1
inline constexpr double kSensitivityCheckSteps[] = {1e-3, 1e-5};  // the step check

struct SensitivityRow {
  int j = 0;                 // 1-based θ index
  double theta = 0.0;        // θ_nom,j
  double raw_y2 = 0.0;       // θ_j² Σ (∂ŷ2/∂θ_j)² / f_s, A²·s
  double raw_y1 = 0.0;       // θ_j² Σ (∂y1/∂θ_j)² / f_s, H⁻²·s
  double y2 = 0.0;           // normalised by the largest raw_y2
  double y1 = 0.0;           // normalised by the largest raw_y1
  std::vector<double> y1_check;  // normalised S_j^y1 with each of kSensitivityCheckSteps
  double y1_step_change = 0.0;   // max over the check steps of |y1_check − y1| / y1
  // The same over the free flight (t_k < free_flight_end).
  double raw_y1_free = 0.0;
  double y1_free = 0.0;
  std::vector<double> y1_free_check;
  double y1_free_step_change = 0.0;
  double free_flight_end = 0.0;  // earliest first contact over the nominal and every perturbed run of j, s
};

struct SensitivityTable {
  std::vector<SensitivityRow> rows;  // j = 1..6 (and 8, 9 under `stops`): the adapted set of the mapping
  double step = kSensitivityStep;
  double max_step_change = 0.0;      // over the rows with y1 ≥ 1e-3 (smaller entries are rounding noise)
  double max_free_step_change = 0.0; // the same for y1_free
  std::string error;                 // "" on success (e.g. θ_nom infeasible under this timeline)
};

// The table for the config's timeline, supply, mapping, stops, pull-in and plant options (noise-free z).
SensitivityTable sensitivity_table(const Config& config);

// The same S for an arbitrary response: S_j = θ_j² Σ_k d_k² / f_s for the derivative column d.
double sensitivity_measure(double theta_j, const double* derivative, int samples, double f_s);

}  // namespace r2r
