// ceres (plugins/ceres): identifying θ from the whole current residual gives the exact-model tracking in a
// handful of operations under `stops`; under `paper` it asks θ̂1..6 = θ1..6 with the stops nominal (§4).
#include <cstdio>

#include "device_loop.hpp"
#include "r2r/model/device.hpp"

namespace r2r {
namespace {

TEST(Ceres, StopsMappingTracksWithinThirtyOperations) {
  for (std::uint64_t d = 0; d < 5; ++d) {
    const std::vector<OperationRecord> r = test::run_device(test::device_config(d, Mapping::stops, "ceres"), 30);
    int first = 0;
    double worst_late = 0.0;  // over operations 21..30
    for (const OperationRecord& rec : r) {
      if (first == 0 && test::ranked(rec.metrics.nrmse_z) <= 1e-2) first = static_cast<int>(rec.k);
      if (rec.k > 20) worst_late = std::max(worst_late, test::ranked(rec.metrics.nrmse_z));
    }
    std::printf("device %llu: NRMSE_z <= 1 %% from operation %d; worst of operations 21..30: %.2e\n",
                static_cast<unsigned long long>(d), first, worst_late);
    EXPECT_GT(first, 0) << "device " << d << " never reached NRMSE_z <= 1 % in 30 operations";
    EXPECT_LE(worst_late, 1e-2) << "device " << d;
    EXPECT_LE(worst_late, 1e-3) << "device " << d << ": the exact model should track to the integrator's floor";
  }
}

TEST(Ceres, IdentifiesTheDeviceUnderStops) {
  const Config c = test::device_config(2, Mapping::stops, "ceres");
  const std::vector<OperationRecord> r = test::run_device(c, 10);
  const Theta truth = theta_of(c.device.resolve());
  for (int j : {1, 3, 4, 5, 6, 8, 9})  // θ2 (damping) is barely visible and not checked
    EXPECT_NEAR(r.back().theta_used(j) / truth(j), 1.0, 1e-4) << "theta" << j;
}

TEST(Ceres, ExtendedModelFitsAnEddyPlantLikeTheModelOfSectionThree) {
  // §11 extended model: with θ10 in the model the eddy plant is inside the model class again, so ceres must
  // track it to the integrator's floor within 30 operations, as it does the plant of §2 (the test above), and
  // identify θ10 = 1/R_e = ε/R. Without θ10 the same plant leaves NRMSE_z at the percent level (§11.1).
  for (std::uint64_t d = 0; d < 2; ++d) {
    for (double epsilon : {0.02, 0.1}) {
      Config c = test::device_config(d, Mapping::stops, "ceres");
      c.model.eddy = true;
      c.plant.effects.dynamics.eddy_epsilon = epsilon;
      const std::vector<OperationRecord> r = test::run_device(c, 30);
      double worst_late = 0.0;  // over operations 21..30
      for (const OperationRecord& rec : r)
        if (rec.k > 20) worst_late = std::max(worst_late, test::ranked(rec.metrics.nrmse_z));
      const double theta10_true = epsilon / c.device.resolve().R;
      std::printf("device %llu, epsilon %.2f: worst NRMSE_z of operations 21..30 %.2e, theta10/true %.6f\n",
                  static_cast<unsigned long long>(d), epsilon, worst_late,
                  r.back().theta_used(Theta::kEddy) / theta10_true);
      EXPECT_LE(worst_late, 1e-3) << "device " << d << ", epsilon " << epsilon;
      EXPECT_NEAR(r.back().theta_used(Theta::kEddy) / theta10_true, 1.0, 1e-3) << "device " << d;
    }
  }
  // The same plant without θ10 in the model: ceres' best fit of the §3 model cannot reach that floor.
  Config c = test::device_config(0, Mapping::stops, "ceres");
  c.plant.effects.dynamics.eddy_epsilon = 0.1;
  const std::vector<OperationRecord> r = test::run_device(c, 10);
  std::printf("device 0, epsilon 0.10, model of section 3: NRMSE_z of operation 10 %.2e\n",
              test::ranked(r.back().metrics.nrmse_z));
  EXPECT_GT(test::ranked(r.back().metrics.nrmse_z), 1e-3);
}

TEST(Ceres, ExtendedModelFitsAPlantWithoutAnEddyLoop) {
  // θ10 starts on its lower bound (0) and the plant has no eddy loop (ε = 0): the central differences of the fit
  // step below the bound, where the model must still answer (it once failed every Jacobian there and left the
  // fit at θ_nom: NRMSE_z 0.16–0.63 after 15 operations). The fit finds the plant of §2 and θ10 = 0.
  for (std::uint64_t d = 0; d < 2; ++d) {
    Config c = test::device_config(d, Mapping::stops, "ceres");
    c.model.eddy = true;
    const std::vector<OperationRecord> r = test::run_device(c, 30);
    double worst_late = 0.0;  // over operations 21..30
    for (const OperationRecord& rec : r)
      if (rec.k > 20) worst_late = std::max(worst_late, test::ranked(rec.metrics.nrmse_z));
    std::printf("device %llu, epsilon 0, extended model: worst NRMSE_z of operations 21..30 %.2e, theta10 %.3e S\n",
                static_cast<unsigned long long>(d), worst_late, r.back().theta_used(Theta::kEddy));
    EXPECT_LE(worst_late, 1e-3) << "device " << d;
    EXPECT_GE(r.back().theta_used(Theta::kEddy), 0.0);                       // never below its bound
    EXPECT_LT(r.back().theta_used(Theta::kEddy), 1e-3 * c.model.theta10_scale) << "device " << d;  // ε̂ ≈ 0
  }
}

TEST(Ceres, PaperMappingAsksTheIdentifiedThetaWithNominalStops) {
  const Config c = test::device_config(1, Mapping::paper, "ceres");
  const std::vector<OperationRecord> r = test::run_device(c, 6);
  const Theta truth = theta_of(c.device.resolve());
  const Theta nominal = theta_of(Rho::nominal());
  for (int j : {1, 3, 4, 5, 6}) EXPECT_NEAR(r.back().theta_used(j) / truth(j), 1.0, 1e-4) << "theta" << j;
  EXPECT_EQ(r.back().theta_used(8), nominal(8));
  EXPECT_EQ(r.back().theta_used(9), nominal(9));
}

TEST(Ceres, TwinProposalFindsTheR2rImCompromiseInAFewOperations) {
  // Under `paper` R2R-IM's Nelder–Mead needs ~300 operations to reach its J level; asking the minimiser of J on
  // the identified twin gets there (within 20 %) in ten.
  int reached = 0;
  for (std::uint64_t d = 0; d < 5; ++d) {
    const double level =
        test::tail_median(test::run_device(test::device_config(d, Mapping::paper, "nelder_mead"), 300), 20, test::J_of);
    const std::vector<OperationRecord> r =
        test::run_device(test::device_config(d, Mapping::paper, "ceres", "propose: twin\n"), 10);
    const double J = test::ranked(r.back().metrics.J);
    std::printf("device %llu: nelder_mead's operation-300 J %.3e, ceres twin's operation-10 J %.3e\n",
                static_cast<unsigned long long>(d), level, J);
    if (J <= 1.2 * level) ++reached;
  }
  EXPECT_GE(reached, 4);
}

}  // namespace
}  // namespace r2r
