// Drift across operations (case study §11.3): the device's life as a schedule applied to ρ between operations,
// keyed by the operation number, never a change inside the ODE of one operation.
//   R_k = R (1 + α_Cu ΔT_k), ΔT_k piecewise linear through the configured (operation, ΔT) points, held constant
//   before the first point and after the last;
//   step changes: from operation k_j on, ρ_j ← ρ_j (1 + relative_j) (several steps multiply).
// Steps are applied first, then the temperature: a step of R is a step of the cold resistance.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "r2r/model/rho.hpp"

namespace r2r {

struct TemperaturePoint {
  std::int64_t operation = 0;  // operation number (0: the power-up measurement)
  double delta_T = 0.0;        // coil temperature rise over the cold coil, K
};

struct ParameterStep {
  std::int64_t operation = 1;  // first operation with the changed value
  int component = 1;           // index in ρ order (0 = m, 1 = k_s, ..., 8 = R)
  double relative = 0.0;       // ρ_j ← ρ_j (1 + relative), 1
};

struct DriftOptions {
  static constexpr double kAlphaCopper = 3.93e-3;  // α_Cu of copper at 20 °C, 1/K
  double alpha_cu = kAlphaCopper;                  // temperature coefficient of R, 1/K
  std::vector<TemperaturePoint> temperature;       // (operation, ΔT) points, operations increasing; empty: none
  std::vector<ParameterStep> steps;                // step changes of ρ

  bool active() const { return !temperature.empty() || !steps.empty(); }
  double delta_T(std::int64_t operation) const;                 // K
  Rho at(const Rho& rho, std::int64_t operation) const;         // ρ of that operation
  // "" when usable; else "key: message" lines (keys alpha_cu, temperature[i], steps[i].operation, ...).
  std::string validate() const;

  // The case study's defaults: ΔT from 0 to 40 K over operations 1–200, held to 400, back to 0 by 600; and
  // k_s −3 % from operation 300 (spring fatigue, a re-mounted device).
  static std::vector<TemperaturePoint> standard_temperature_path();
  static ParameterStep standard_step();
};

// ρ order index of a component name ("m", "k_s", ..., "R"); −1 if none.
int rho_component(const std::string& name);

}  // namespace r2r
