// Gap reluctance curvature (§11.2): the force the plant applies is −∂W_field/∂z (checked by finite differences
// of a field energy integrated here from the plant's own current law), and κ → 0 is today's plant bit for bit.
#include <gtest/gtest.h>

#include <cmath>

#include "r2r/model/device.hpp"
#include "r2r/plant/magnetic_circuit.hpp"
#include "support/operation.hpp"

namespace r2r {
namespace {

// W(z, λ) = ∫₀^λ i_m(z, λ') dλ' by composite Simpson (2000 panels) of MagneticCircuit::magnetizing_current.
double field_energy(const MagneticCircuit& mc, double z, double lambda) {
  constexpr int n = 2000;
  const double h = lambda / n;
  double s = mc.magnetizing_current(z, 0.0) + mc.magnetizing_current(z, lambda);
  for (int j = 1; j < n; ++j) s += (j % 2 ? 4.0 : 2.0) * mc.magnetizing_current(z, j * h);
  return s * h / 3.0;
}

TEST(GapCurvature, ForceIsMinusTheFieldEnergysGapDerivative) {
  for (double kappa : {0.0, 0.02, 0.1, 0.5}) {
    for (std::uint64_t d = 0; d < 3; ++d) {
      const Rho rho = device_rho(1, d);
      DynamicsOptions o;
      o.gap_kappa = kappa;
      const MagneticCircuit mc(rho, o);
      for (double z : {0.0, 0.2e-3, 0.5e-3, 0.9e-3}) {
        for (double lambda : {0.005, 0.015, 0.02}) {
          // Central differences (also at z = 0: the law is smooth through it); error ~ dz^2 W''' < 1e-8.
          const double dz = 1e-7;  // m
          const double zl = z - dz, zr = z + dz;
          const double dW_dz = (field_energy(mc, zr, lambda) - field_energy(mc, zl, lambda)) / (zr - zl);
          // The pull toward z_min is the force −∂W/∂z points at: magnetic_force = +∂W/∂z at fixed λ.
          EXPECT_NEAR(mc.magnetic_force(z, lambda), dW_dz, 1e-7 * std::fabs(dW_dz))
              << "kappa " << kappa << " z " << z << " lambda " << lambda;
        }
      }
      if (kappa > 0) {
        // Fringing flattens the gap law: less reluctance and less pull than the straight line at the open stop.
        EXPECT_LT(mc.gap_reluctance(rho.z_max), rho.R_g0 + rho.k_g * rho.z_max);
        EXPECT_LT(mc.gap_slope(rho.z_max), rho.k_g);
        EXPECT_EQ(mc.gap_slope(0.0), rho.k_g);
      }
    }
  }
}

class GapCurvaturePlant : public ::testing::TestWithParam<Integrator> {};

// κ = 1e-300 runs the curved law's divisions and must round to the straight gap of §2 exactly.
TEST_P(GapCurvaturePlant, VanishingKappaIsTodaysPlantBitForBit) {
  for (std::uint64_t d = 0; d < 3; ++d) {
    const Rho rho = device_rho(1, d);
    SimOptions plain = testing::with_integrator(GetParam());
    SimOptions tiny = plain;
    tiny.effects.dynamics.gap_kappa = 1e-300;
    const Theta th = testing::true_theta(rho, Mapping::stops);
    const auto a = testing::operate(rho, th, plain), b = testing::operate(rho, th, tiny);
    for (std::size_t k = 0; k < a.trace.z.size(); ++k) {
      ASSERT_EQ(a.trace.z[k], b.trace.z[k]) << k;
      ASSERT_EQ(a.capture.i[k], b.capture.i[k]) << k;
    }
    EXPECT_EQ(a.metrics.v_c, b.metrics.v_c);
    EXPECT_EQ(a.trace.t_end, b.trace.t_end);
  }
}

// The model (§3) cannot match a curved gap: with θ̂ = θ of the straight-line device the held-open current is
// too small (R_g(z_max) is lower) and the armature is pulled harder than planned near the open stop.
TEST_P(GapCurvaturePlant, CurvatureMovesTheHeldOpenCurrentAndTheLanding) {
  const Rho rho = device_rho(1, 0);
  SimOptions so = testing::with_integrator(GetParam());
  const Theta th = testing::true_theta(rho, Mapping::stops);
  const auto straight = testing::operate(rho, th, so);
  so.effects.dynamics.gap_kappa = 0.05;
  const auto curved = testing::operate(rho, th, so);
  const std::size_t k = 150;  // pre-flux, held open
  ASSERT_EQ(curved.trace.z[k], rho.z_max);
  // i = λ (R_g + R_c0 …): the same profile builds a flux whose current is lower by the lower R_g(z_max).
  EXPECT_LT(curved.trace.i[k], straight.trace.i[k]);
  EXPECT_GT(curved.metrics.nrmse_z, 10 * straight.metrics.nrmse_z);
}

INSTANTIATE_TEST_SUITE_P(BothPlants, GapCurvaturePlant, ::testing::Values(Integrator::fast, Integrator::cvode),
                         [](const auto& info) { return std::string(to_string(info.param)); });

}  // namespace
}  // namespace r2r
