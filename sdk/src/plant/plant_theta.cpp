#include "r2r/plant/plant_theta.hpp"

namespace r2r {

Theta plant_theta(const Rho& rho, const PlantEffects& effects) {
  Theta theta = theta_of(rho);
  // ε = R/R_e (magnetic_circuit.hpp), so 1/R_e = ε/R with the coil resistance of the device as built.
  theta(Theta::kEddy) = effects.dynamics.eddy_epsilon / rho.R;
  return theta;
}

}  // namespace r2r
