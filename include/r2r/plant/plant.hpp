// What any plant (the simulator or a relay driver) does for the controller: play a voltage profile and return
// the sampled coil current.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace r2r {

// What a plant returns for one operation (§5). Outcome data, not faults.
struct Capture {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::int64_t operation = 0;   // id of the operation the capture belongs to
  std::vector<double> i;        // sampled current at t_k, k = 0..N−1, A
  double R_hat = kNaN;          // coil resistance measured after the hold, Ω
  bool impact_measured = false; // the plant has an impact-velocity sensor (v_c below is a measurement)
  double v_c = kNaN;            // largest impact speed, when measured (NaN also when no impact), m/s
  double v_c_first = kNaN;      // first impact speed, when measurable, m/s
  bool closed_known = false;    // whether `closed` is a measurement
  bool closed = false;          // held closed at t_f
  bool pull_in_applied = false; // the pull-in guarantee ran
  bool failure = false;         // still not closed after the pull-in phase (a simulator knows; a driver cannot)
  // Flux actuation: the voltage the coil received over [t_k, t_k+1) (its mean: the loop's command after the
  // driver's gain, drop, lag and rails), V, and how many of the loop's commands hit a supply rail. Empty (and 0) in
  // voltage actuation, where the command is the profile itself.
  std::vector<double> u;
  int clipped = 0;
};

// Flux actuation (docs/model.md): what the driver's flux loop is given for one operation, sample k of each span
// for t_k. The loop forms u_k = clip(u_ff,k + K_p (x3_ref,k − λ̂_k) + K_i Σ …) with λ̂ from its R̂.
struct FluxReference {
  std::span<const double> u_ff;    // the feedforward held over [t_k, t_k+1) (the voltage profile), V
  std::span<const double> x3_ref;  // the flux-linkage reference at t_k, Wb
  double R_hat = 0;                // the coil resistance the driver integrates λ̂ with, Ω
};

// A fault: the plant could not do what was asked (not an outcome of the operation).
struct PlantFault {
  bool ok = true;
  std::string reason;
};

class Plant {
 public:
  Plant() = default;
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;
  virtual ~Plant() = default;

  // R̂ measured once at power-up (a small DC voltage, steady current), Ω.
  virtual double power_up_resistance() = 0;
  // Plays u (held over [t_k, t_k+1)) and fills `out`. `operation` keys the noise streams and tags the capture.
  virtual PlantFault execute(std::span<const double> u, std::int64_t operation, Capture* out) = 0;
  // Flux actuation: the driver tracks `ref` with its loop and reports the voltage it applied in Capture::u. A plant
  // whose driver cannot track flux returns a fault.
  virtual PlantFault execute(const FluxReference& ref, std::int64_t operation, Capture* out) {
    (void)ref, (void)operation, (void)out;
    return {false, "this plant's driver cannot track a flux reference (actuation: flux)"};
  }
};

}  // namespace r2r
