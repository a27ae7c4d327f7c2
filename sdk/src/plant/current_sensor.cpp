#include "r2r/plant/current_sensor.hpp"

#include <algorithm>
#include <cmath>

namespace r2r {

CurrentSensor::CurrentSensor(const CurrentSensorOptions& chain, const SensorOptions& sensor, double dt)
    : chain_(chain), sensor_(sensor), chain_active_(chain.active()) {
  if (chain.cutoff > 0.0) {
    const double tau = 1.0 / (2.0 * M_PI * chain.cutoff);
    a_ = std::exp(-dt / tau);
    b_ = 1.0 - tau * (1.0 - a_) / dt;
  }
  line_.assign(static_cast<std::size_t>(std::max(chain.delay, 0)), 0.0);
  reset();
}

void CurrentSensor::reset() {
  y_ = 0.0;
  x_prev_ = 0.0;
  first_ = true;
  std::fill(line_.begin(), line_.end(), chain_.offset);  // before the window: the reading of no current
  head_ = 0;
}

double CurrentSensor::digitise(double i, NoiseStream& noise) const {
  if (sensor_.current_sigma > 0.0) i += sensor_.current_sigma * noise.normal();
  if (sensor_.adc) {
    const double lsb = 2.0 * sensor_.adc_range / std::ldexp(1.0, sensor_.adc_bits);
    i = std::clamp(std::round(i / lsb) * lsb, -sensor_.adc_range, sensor_.adc_range - lsb);
  }
  return i;
}

double CurrentSensor::sample(double i_before, double i_after, NoiseStream& noise) {
  if (!chain_active_) return digitise(i_after, noise);
  double x = i_after;
  if (chain_.cutoff > 0.0) {
    // The filter's output at t_k: continuous through the jump at t_k, so it follows the interval that ended.
    if (!first_) y_ = a_ * y_ + (1.0 - a_) * x_prev_ + b_ * (i_before - x_prev_);
    first_ = false;
    x_prev_ = i_after;
    x = y_;
  }
  double reading = chain_.gain * x + chain_.offset;
  if (!line_.empty()) {
    const double delayed = line_[head_];
    line_[head_] = reading;
    head_ = (head_ + 1) % line_.size();
    reading = delayed;
  }
  return digitise(reading, noise);
}

double CurrentSensor::steady(double i, NoiseStream& noise) const {
  if (!chain_active_) return digitise(i, noise);
  return digitise(chain_.gain * i + chain_.offset, noise);
}

}  // namespace r2r
