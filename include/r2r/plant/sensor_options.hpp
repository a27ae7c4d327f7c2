// The §9 sensor model of the simulated plant: white current noise, the ADC, the power-up R̂ noise and whether an
// impact sensor exists. Noise streams are counter-based on (seed, device index, operation): model/noise.hpp.
#pragma once

#include <string>

#include "r2r/defaults.hpp"

namespace r2r {

struct SensorOptions {
  double current_sigma = 0.0;      // white current noise, A (0: none)
  bool adc = false;                // quantise the current
  int adc_bits = defaults::kAdcBits;
  double adc_range = defaults::kAdcRange;  // ±A
  double resistance_sigma = 0.0;   // noise of the power-up R̂, Ω
  bool impact_sensor = true;       // report v_c in the capture (needed by R2R-DM)
  std::string validate() const;
};

}  // namespace r2r
