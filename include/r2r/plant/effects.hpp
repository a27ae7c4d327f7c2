// The plant beyond the model (case study §11): every effect of the simulated relay that the model of §3 does
// not describe, each off by default, each with its magnitude, combinable, and the realistic bundle as one preset.
// The stages that do them: Driver (plant/driver.hpp), MagneticCircuit (plant/magnetic_circuit.hpp: eddy loop,
// gap curvature), CurrentSensor (plant/current_sensor.hpp), ImpactSensor (plant/impact_sensor.hpp), and the
// drift schedule (model/drift.hpp). White noise, the ADC (SensorOptions) and restitution (ContactOptions) are
// older effects of the same list (§11.4, §11.7) that keep their keys.
#pragma once

#include <string>

#include "r2r/model/drift.hpp"
#include "r2r/plant/current_sensor.hpp"
#include "r2r/plant/driver.hpp"
#include "r2r/plant/impact_sensor.hpp"
#include "r2r/plant/magnetic_circuit.hpp"

namespace r2r {

struct SimOptions;

struct PlantEffects {
  DriverOptions driver;                // §11.5
  DynamicsOptions dynamics;            // §11.1 eddy currents, §11.2 gap curvature
  DriftOptions drift;                  // §11.3
  CurrentSensorOptions current_sensor; // §11.4 (gain, offset, filter, delay)
  ImpactSensorOptions impact_sensor;   // §11.6
  bool any() const {
    return driver.active() || dynamics.active() || drift.active() || current_sensor.active() ||
           impact_sensor.active();
  }
  // "" when usable; else "key: message" lines, keys relative to plant.effects ("eddy.epsilon", ...).
  std::string validate() const;
};

enum class EffectsPreset {
  none,       // the plant of §2 (every effect off)
  realistic,  // the realistic bundle of §11
};
const char* to_string(EffectsPreset p);
bool parse_effects_preset(const std::string& s, EffectsPreset* out);

// Sets every option the preset names (the effects and, for `realistic`, the current noise and the ADC of
// SimOptions::sensor) and resets the other effects to off. The realistic bundle of §11: ε = 0.03, κ = 0.02,
// 1 mA noise + 12-bit ADC over ±1 A + a 50 kHz filter, sensor gain 1.01, V_drop = 0.3 V, the impact sensor
// σ_r = 0.1, σ_f = 0.01 m/s and the temperature path of §11.3.
void apply_preset(EffectsPreset preset, SimOptions* options);

// The canonical description of what a simulated plant does beyond §2, for every record, summary and report:
// "none", or one "name(key=value, ...)" per effect in a fixed order with the non-default magnitudes, e.g.
// "eddy(epsilon=0.03) gap(kappa=0.02) current_noise(sigma=0.001)". Numbers round-trip.
std::string effects_text(const SimOptions& options);
// The same as a JSON value: the string "none", or an object {"eddy": {"epsilon": 0.03}, ...}.
std::string effects_json(const SimOptions& options);

}  // namespace r2r
