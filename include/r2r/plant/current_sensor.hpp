// The current sensor of the simulated plant, applied online sample by sample (case study §5, §9, §11.4):
// a first-order anti-alias filter (cutoff f_c) on the coil current, gain and offset, a delay of d samples, then
// white noise σ and the ADC. The chain part (filter, gain, offset, delay) is off by default; off, a sample is
// the noise and ADC of §9 applied to i(t_k⁺), exactly as before.
//
// The filter acts on the continuous current, reconstructed between the plant's samples as the straight line
// from i(t_{k−1}⁺) to i(t_k⁻) (exact for a current linear over the interval; the jump of §11.1 at t_k sits at
// the interval boundary, where the filter's output is continuous). Over one interval of length h the exact
// response of y' = (x − y)/τ to that line is y_k = a y_{k−1} + (1 − a) x0 + (x1 − x0)(1 − τ(1 − a)/h), a = e^{−h/τ}.
#pragma once

#include <string>
#include <vector>

#include "r2r/model/noise.hpp"
#include "r2r/plant/sensor_options.hpp"

namespace r2r {

struct CurrentSensorOptions {
  double gain = 1.0;    // reading / current, 1
  double offset = 0.0;  // added to the reading, A
  double cutoff = 0.0;  // f_c of the first-order anti-alias filter, Hz (0: none)
  int delay = 0;        // samples between the instant of a current and its reading
  bool active() const { return gain != 1.0 || offset != 0.0 || cutoff != 0.0 || delay != 0; }
  // "" when usable; else "key: message" lines (keys gain, offset, cutoff, delay).
  std::string validate() const;
};

class CurrentSensor {
 public:
  // dt: the sample period, s. Allocates the delay line once.
  CurrentSensor(const CurrentSensorOptions& chain, const SensorOptions& sensor, double dt);

  void reset();  // at rest: no current has flowed, the filter and the delay line hold zero current

  // The reading at t_k from the coil current just before (t_k⁻, 0 at k = 0) and just after (t_k⁺) the sample
  // instant; draws the white noise from `noise`.
  double sample(double i_before, double i_after, NoiseStream& noise);
  // A settled current as the sensor reads it (the R̂ measurement): gain, offset, noise, ADC.
  double steady(double i, NoiseStream& noise) const;

  // White noise then the mid-tread ADC over ±range (saturating), the §9 sensor.
  double digitise(double i, NoiseStream& noise) const;
  // Whether digitise() returns its argument unchanged and draws no noise (no white noise, no ADC).
  bool exact() const { return !(sensor_.current_sigma > 0.0) && !sensor_.adc; }

 private:
  CurrentSensorOptions chain_;
  SensorOptions sensor_;
  bool chain_active_;
  double a_ = 0.0, b_ = 0.0;   // filter: y_k = a y + (1 − a) x0 + b (x1 − x0)
  double y_ = 0.0;             // filter output at the last sample instant, A
  double x_prev_ = 0.0;        // i(t_{k−1}⁺), A
  bool first_ = true;
  std::vector<double> line_;   // delay line (ring) of gain/offset readings
  std::size_t head_ = 0;
};

}  // namespace r2r
