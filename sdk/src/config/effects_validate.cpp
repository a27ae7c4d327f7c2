// The validate() methods of the §11 effect options (plant/effects.hpp and the stage headers, model/drift.hpp).
// Each returns "" when usable, else "key: message" lines with the YAML key names under plant.effects, naming
// the value and the allowed range, so the loader points at the line that set it.
#include <cmath>
#include <string>

#include "problems.hpp"
#include "r2r/model/drift.hpp"
#include "r2r/plant/effects.hpp"

namespace r2r {

namespace {

using config_detail::format_number;
using config_detail::Problems;

// The allowed ranges, named once (docs/config.md lists the same).
constexpr double kMaxEpsilon = 1.0;       // ε = R/R_e: an eddy loop of the coil's own resistance is extreme
constexpr double kMaxKappa = 1.0;         // κ: R_g(z_max) falls to half the linear value at κ = 1
constexpr double kMinGain = 0.5, kMaxGain = 1.5;  // driver and sensor gains, 1
constexpr double kMaxDrop = 5.0;          // V_drop, V
constexpr double kMaxLag = 1e-3;          // τ_u, s (the window is 8 ms)
constexpr double kMaxOffset = 0.1;        // |offset|, A
constexpr double kMaxCutoff = 1e7;        // f_c, Hz
constexpr int kMaxDelay = 100;            // samples
constexpr double kMaxSigmaR = 1.0;        // σ_r, 1
constexpr double kMaxSigmaF = 1.0;        // σ_f, m/s
constexpr double kMaxAlpha = 1e-2;        // α, 1/K
constexpr double kMinDeltaT = -100.0, kMaxDeltaT = 200.0;  // ΔT, K
constexpr double kMaxRelativeStep = 0.5;  // |relative| of a step change, 1

}  // namespace

std::string DriverOptions::validate() const {
  Problems p;
  p.in_interval("gain", gain, kMinGain, kMaxGain, "");
  p.in_interval("drop", drop, 0.0, kMaxDrop, "V");
  p.in_interval("lag", lag, 0.0, kMaxLag, "s");
  return p.str();
}

std::string DynamicsOptions::validate() const {
  Problems p;
  p.in_interval("eddy.epsilon", eddy_epsilon, 0.0, kMaxEpsilon, "");
  p.in_interval("gap.kappa", gap_kappa, 0.0, kMaxKappa, "");
  return p.str();
}

std::string CurrentSensorOptions::validate() const {
  Problems p;
  p.in_interval("gain", gain, kMinGain, kMaxGain, "");
  p.in_interval("offset", offset, -kMaxOffset, kMaxOffset, "A");
  p.in_interval("cutoff", cutoff, 0.0, kMaxCutoff, "Hz");
  p.in_range("delay", delay, 0, kMaxDelay);
  return p.str();
}

std::string ImpactSensorOptions::validate() const {
  Problems p;
  p.in_interval("sigma_r", sigma_r, 0.0, kMaxSigmaR, "");
  p.in_interval("sigma_f", sigma_f, 0.0, kMaxSigmaF, "m/s");
  return p.str();
}

std::string DriftOptions::validate() const {
  Problems p;
  p.in_interval("alpha_cu", alpha_cu, 0.0, kMaxAlpha, "1/K");
  for (std::size_t j = 0; j < temperature.size(); ++j) {
    const std::string key = "temperature[" + std::to_string(j) + "]";
    const TemperaturePoint& t = temperature[j];
    if (t.operation < 0)
      p.add(key, "operation must be >= 0, got " + std::to_string(t.operation));
    else if (j > 0 && t.operation <= temperature[j - 1].operation)
      p.add(key, "operations must increase: " + std::to_string(t.operation) + " after " +
                     std::to_string(temperature[j - 1].operation));
    p.in_interval(key, t.delta_T, kMinDeltaT, kMaxDeltaT, "K");
    if (std::isfinite(alpha_cu) && std::isfinite(t.delta_T) && !(1.0 + alpha_cu * t.delta_T > 0.0))
      p.add(key, "1 + alpha_cu * delta_T must be > 0 (a positive resistance), got " +
                     format_number(1.0 + alpha_cu * t.delta_T));
  }
  for (std::size_t j = 0; j < steps.size(); ++j) {
    const std::string key = "steps[" + std::to_string(j) + "]";
    const ParameterStep& s = steps[j];
    if (s.operation < 1) p.add(key + ".operation", "must be >= 1, got " + std::to_string(s.operation));
    if (s.component < 0 || s.component >= Rho::kDrawn)
      p.add(key + ".parameter", "must be a component of rho (m, k_s, z_s, c, k_g, R_g0, R_c0, lambda_sat, R)");
    if (p.in_interval(key + ".relative", s.relative, -kMaxRelativeStep, kMaxRelativeStep, "") && s.relative == 0.0)
      p.add(key + ".relative", "must not be 0 (a step that changes nothing)");
  }
  return p.str();
}

std::string PlantEffects::validate() const {
  Problems p;
  p.add_prefixed("driver.", driver.validate());
  p.add_prefixed("", dynamics.validate());  // its keys are eddy.epsilon, gap.kappa
  p.add_prefixed("drift.", drift.validate());
  p.add_prefixed("current_sensor.", current_sensor.validate());
  p.add_prefixed("impact_sensor.", impact_sensor.validate());
  return p.str();
}

}  // namespace r2r
