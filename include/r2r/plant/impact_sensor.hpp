// The impact sensor of the simulated plant (case study §11.6): what R2R-DM sees on hardware (a microphone or an
// accelerometer), not an oracle. Each impact of speed v is read as v̂ = v (1 + σ_r n₁) + σ_f |n₂|, n ~ N(0, 1);
// the capture reports the largest reading and the first. Off (σ_r = σ_f = 0) the readings are the exact speeds.
// Its noise comes from a stream of its own (NoiseStream::kImpactSalt), so the current noise draws are unchanged.
#pragma once

#include <cmath>
#include <string>

#include "r2r/model/noise.hpp"

namespace r2r {

struct ImpactSensorOptions {
  double sigma_r = 0.0;  // relative error σ_r, 1
  double sigma_f = 0.0;  // floor σ_f (a reading of noise even for a soft touch), m/s
  bool active() const { return sigma_r != 0.0 || sigma_f != 0.0; }
  // "" when usable; else "key: message" lines (keys sigma_r, sigma_f).
  std::string validate() const;
  // One reading of an impact of speed v, m/s; draws two normals.
  double read(double v, NoiseStream& noise) const {
    const double n1 = noise.normal();
    const double n2 = noise.normal();
    return v * (1.0 + sigma_r * n1) + sigma_f * std::fabs(n2);
  }
};

}  // namespace r2r
