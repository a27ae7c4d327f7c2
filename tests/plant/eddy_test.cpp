// Eddy currents (§11.1) in both plants: the limit ε → 0 is today's plant bit for bit, the coil current steps by
// ε Δu / (R (1 + ε)) at a voltage step, energy is conserved per operation, and the sanity numbers of §11.1.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "r2r/model/device.hpp"
#include "support/operation.hpp"

namespace r2r {
namespace {

class Eddy : public ::testing::TestWithParam<Integrator> {};

void expect_same_bits(const testing::OperationResult& a, const testing::OperationResult& b) {
  ASSERT_EQ(a.trace.z.size(), b.trace.z.size());
  for (std::size_t k = 0; k < a.trace.z.size(); ++k) {
    ASSERT_EQ(a.trace.z[k], b.trace.z[k]) << k;
    ASSERT_EQ(a.trace.v[k], b.trace.v[k]) << k;
    ASSERT_EQ(a.trace.lambda[k], b.trace.lambda[k]) << k;
    // The eddy term eps * lambda_dot / R is below half an ulp of every non-zero current; only the exact zero of
    // the current at t = 0 (lambda = 0) shows it, as a number of order 1e-305.
    if (a.capture.i[k] == 0.0)
      ASSERT_LT(std::fabs(b.capture.i[k]), 1e-290) << k;
    else
      ASSERT_EQ(a.capture.i[k], b.capture.i[k]) << k;
  }
  ASSERT_EQ(a.trace.impacts.size(), b.trace.impacts.size());
  for (std::size_t j = 0; j < a.trace.impacts.size(); ++j) EXPECT_EQ(a.trace.impacts[j].speed, b.trace.impacts[j].speed);
  EXPECT_EQ(a.trace.t_end, b.trace.t_end);
  EXPECT_EQ(a.capture.R_hat, b.capture.R_hat);
}

// ε = 1e-300 runs every line of the eddy code (the division by 1 + ε, the λ̇/R_e term) and must round to the
// plant of §2 exactly, on random devices and θ̂, under both mappings.
TEST_P(Eddy, VanishingEpsilonIsTodaysPlantBitForBit) {
  for (std::uint64_t d = 0; d < 3; ++d) {
    const Rho rho = device_rho(1, d);
    for (Mapping m : {Mapping::paper, Mapping::stops}) {
      SimOptions plain = testing::with_integrator(GetParam());
      SimOptions tiny = plain;
      tiny.effects.dynamics.eddy_epsilon = 1e-300;
      const Theta th = testing::true_theta(rho, m);
      expect_same_bits(testing::operate(rho, th, plain), testing::operate(rho, th, tiny));
    }
  }
}

// Two profiles equal up to sample k, then u1 and u2: the plants share the state at t_k, so the difference of
// their samples at t_k is the jump i(t_k⁺) − i(t_k⁻) of the coil current alone.
TEST_P(Eddy, CurrentStepsByEpsilonDeltaUOverROnePlusEpsilon) {
  const Rho rho = Rho::nominal();
  for (double eps : {0.02, 0.1}) {
    SimOptions so = testing::with_integrator(GetParam());
    so.effects.dynamics.eddy_epsilon = eps;
    std::vector<double> a(800, 2.0), b(800, 2.0);  // V: held open throughout
    const std::size_t k = 300;
    for (std::size_t j = k; j < 800; ++j) b[j] = 6.0;
    const auto ra = testing::play(rho, a, so), rb = testing::play(rho, b, so);
    ASSERT_EQ(ra.trace.lambda[k], rb.trace.lambda[k]);
    const double expected = eps * (6.0 - 2.0) / (rho.R * (1.0 + eps));
    EXPECT_NEAR(rb.capture.i[k] - ra.capture.i[k], expected, 1e-12 * expected) << eps;
    EXPECT_EQ(rb.capture.i[k - 1], ra.capture.i[k - 1]);
  }
}

INSTANTIATE_TEST_SUITE_P(BothPlants, Eddy, ::testing::Values(Integrator::fast, Integrator::cvode),
                         [](const auto& info) { return std::string(to_string(info.param)); });

// W_field(z, λ) = ∫₀^λ i_m dλ' in closed form for the current law of §2 with the gap law of §11.2 (λ ≥ 0):
// ½ R_g(z) λ² + R_c0 (−λ_sat λ − λ_sat² ln(1 − λ/λ_sat)). Written here from the equations, not from libr2r.
double field_energy(const Rho& p, double kappa, double z, double lambda) {
  const double r_g = p.R_g0 + p.k_g * z / (1.0 + kappa * z / p.z_max);
  const double s = p.lambda_sat;
  return 0.5 * r_g * lambda * lambda + p.R_c0 * (-s * lambda - s * s * std::log1p(-lambda / s));
}

// ∫ u i dt = ΔW_field + ∫ R i² dt + ∫ R_e i_e² dt + (work of the magnetic force on the armature), per operation,
// window and pull-in, with impacts and every mode change: to 1e-6 of the input energy on CVODE.
TEST(EddyEnergy, BalancesPerOperationOnCvode) {
  struct Case {
    double eps, kappa;
    Mapping mapping;
    std::uint64_t device;
  };
  for (const Case c : {Case{0.02, 0.0, Mapping::stops, 0}, Case{0.1, 0.0, Mapping::paper, 1},
                       Case{0.05, 0.05, Mapping::stops, 2}, Case{0.0, 0.0, Mapping::paper, 0}}) {
    const Rho rho = device_rho(1, c.device);
    SimOptions so = testing::with_integrator(Integrator::cvode);
    so.energy_ledger = true;
    so.effects.dynamics.eddy_epsilon = c.eps;
    so.effects.dynamics.gap_kappa = c.kappa;
    const auto r = testing::operate(rho, testing::true_theta(rho, c.mapping), so);
    const EnergyLedger& e = r.trace.energy;
    ASSERT_TRUE(e.valid);
    ASSERT_GT(r.trace.impacts.size(), 0u);
    const double dW = field_energy(rho, c.kappa, e.z_end, e.lambda_end);  // from λ = 0
    const double residual = e.input - (dW + e.copper + e.eddy + e.mechanical);
    EXPECT_LT(std::fabs(residual), 1e-6 * e.input)
        << "eps " << c.eps << " kappa " << c.kappa << ": input " << e.input << " J, field " << dW << ", copper "
        << e.copper << ", eddy " << e.eddy << ", mechanical " << e.mechanical;
    std::printf("energy balance eps %g kappa %g: input %.6e J, residual %.2e of it\n", c.eps, c.kappa, e.input,
                residual / e.input);
    EXPECT_GT(e.mechanical, 0.0);  // the pull closes the armature
    if (c.eps > 0) {
      EXPECT_GT(e.eddy, 0.0);
    } else {
      EXPECT_EQ(e.eddy, 0.0);
    }
  }
}

TEST(EddyEnergy, LedgerNeedsCvode) {
  SimOptions so;
  so.energy_ledger = true;
  EXPECT_NE(so.validate().find("integrator"), std::string::npos) << so.validate();
}

}  // namespace
}  // namespace r2r
