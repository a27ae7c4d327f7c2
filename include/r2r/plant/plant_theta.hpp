// The true parameters θ of a simulated relay, for the records and reports that compare θ̂ with the truth.
#pragma once

#include "r2r/model/rho.hpp"
#include "r2r/model/theta.hpp"
#include "r2r/plant/effects.hpp"

namespace r2r {

// θ = φ(ρ) of §3, with θ10 = 1/R_e = ε/R when the plant has the eddy loop of §11.1 (0 when it has none: the
// plant is then inside the §3 model, whose θ10 is 0). The extended model's î = ŷ2 + θ10 ẋ3 is then exact.
Theta plant_theta(const Rho& rho, const PlantEffects& effects);

}  // namespace r2r
