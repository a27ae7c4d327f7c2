// ceres (plugins/ceres): identifying θ from the whole current residual gives the exact-model tracking in a
// handful of operations under `stops`; under `paper` it asks θ̂1..6 = θ1..6 with the stops nominal (§4).
#include <cstdio>
#include <string>

#include "../../plugins/common/state_codec.hpp"  // Fnv1a: to write a state of the previous format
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
  // Without the iteration budget: the fits of the first operations run to their end in one tell (the budgeted
  // fit takes more operations to the same point: tests/plugins/ceres_refit_test.cpp).
  const Config c = test::device_config(2, Mapping::stops, "ceres", "iterations_per_operation: 0\n");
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

// The numerical floor of J on the in-class plant without sensor noise (docs/results/robustness/report.md): the
// model-adequacy alarm's J_noise there.
constexpr double kFloorJ = 1e-12;  // A²·s

TEST(Ceres, RestartLeavesASpuriousMinimumOfTheFit) {
  // Seed-1 devices on which the warm-started fit once stayed in a spurious minimum for ever (model-adequacy alarm
  // raised on the in-class plant): 48 and 147 (operation 1 did not show θ9; the fit of operation 2, started on the
  // kink where the model's closed stop is the reference's end, stayed there with θ2 on its bound: J 5e-11 A²·s,
  // NRMSE_z 0.9 %), 193 (the continuation from θ_nom ended at the bounds, relative residual 4.4e-2; its point was
  // infeasible, and so were the 590 fits that followed). With restarts each tracks to the floor within 10, when
  // every tell may finish its fits (without the iteration budget: the restarts cost 300–700 iterations here,
  // 15–35 operations at the default 20; plugins/ceres/README.md).
  for (std::uint64_t d : {48, 147, 193}) {
    const std::vector<OperationRecord> r =
        test::run_device(test::device_config(d, Mapping::stops, "ceres", "iterations_per_operation: 0\n"), 10);
    std::printf("device %llu: J at operation 10 %.3e A^2*s, NRMSE_z %.2e\n", static_cast<unsigned long long>(d),
                r.back().metrics.J, r.back().metrics.nrmse_z);
    EXPECT_LE(test::ranked(r.back().metrics.J), 10 * kFloorJ) << "device " << d;
    EXPECT_LE(test::ranked(r.back().metrics.nrmse_z), 1e-3) << "device " << d;
    EXPECT_FALSE(r.back().fallback) << "device " << d;
  }
  // Without restarts device 147 stays in the minimum: what the restart is for.
  const std::vector<OperationRecord> r =
      test::run_device(
          test::device_config(147, Mapping::stops, "ceres", "{restart: false, iterations_per_operation: 0}"), 10);
  std::printf("device 147 without restarts: J at operation 10 %.3e A^2*s\n", r.back().metrics.J);
  EXPECT_GT(test::ranked(r.back().metrics.J), 10 * kFloorJ);
}

TEST(Ceres, BadRestartOptionsAreRefusedNamingTheOption) {
  for (const char* bad : {"restart_factor: 1\n", "restart_factor: .nan\n", "restart_shift: 0\n",
                          "restart_shift: 0.6\n", "restart: sometimes\n"}) {
    const std::string options = bad;
    const std::string key = options.substr(0, options.find(':'));
    try {
      test::make_strategy(test::device_config(0, Mapping::stops, "ceres", options));
      ADD_FAILURE() << "accepted " << options;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(test::make_strategy(test::device_config(0, Mapping::stops, "ceres",
                                                          "{restart: false, restart_factor: 10, restart_shift: 0.5}")));
}

TEST(Ceres, StateOfTheFormatBeforeRestartsStillLoads) {
  // A daemon that saved a ceres state before restarts existed (format 1: the same fields without the restart
  // state) must still start: the state loads, and the restored strategy asks what the saved one asks.
  const Config c = test::device_config(0, Mapping::stops, "ceres");
  std::unique_ptr<DeviceRun> run = test::device_run(c, test::make_strategy(c));
  OperationRecord rec;
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(run->step(&rec).ok());
  std::string state;
  ASSERT_TRUE(run->strategy().save_state(&state).ok());
  const std::string header4 = "r2r-strategy-state ceres 4\n";
  ASSERT_EQ(state.substr(0, header4.size()), header4);
  std::string old =
      "r2r-strategy-state ceres 1\n" + state.substr(header4.size(), state.rfind("checksum ") - header4.size());
  // Format 4 added the fit under way to format 3, which added the refit's status to format 2, which added the
  // restart state to format 1.
  for (const char* key : {"budget_limited ", "turn_iterations ", "job ", "job_base ", "job_ok ", "job_refitted ",
                          "restart_start ", "restart_goal ", "running ", "progress_x ", "progress_stages ",
                          "progress_stage ", "progress_stage_iterations ", "keep_reference ", "fit_status ",
                          "time_limited ", "failed_fits ", "fit_floor ", "restart_backoff ", "restart_wait ",
                          "restarts "}) {
    const std::size_t at = old.find(std::string("\n") + key);
    ASSERT_NE(at, std::string::npos) << key;
    old.erase(at + 1, old.find('\n', at + 1) - at);
  }
  old += "checksum " + plugins::hex64(plugins::Fnv1a().bytes(old.data(), old.size()).value()) + "\n";
  StrategyInstance restored = test::make_strategy(c);
  const StrategyStatus loaded = restored.load_state(old);
  ASSERT_TRUE(loaded.ok()) << loaded.message;
  Theta a, b;
  ASSERT_TRUE(run->strategy().ask(&a).ok());
  ASSERT_TRUE(restored.ask(&b).ok());
  for (int j = 1; j <= Theta::kSize; ++j) EXPECT_EQ(a(j), b(j)) << "theta" << j;
  // The restart state is what makes format 2: a format-2 state without it is corrupt, not old.
  std::string truncated = "r2r-strategy-state ceres 2\n" + old.substr(std::string("r2r-strategy-state ceres 1\n").size());
  truncated = truncated.substr(0, truncated.rfind("checksum "));
  truncated += "checksum " + plugins::hex64(plugins::Fnv1a().bytes(truncated.data(), truncated.size()).value()) + "\n";
  StrategyInstance fresh = test::make_strategy(c);
  EXPECT_FALSE(fresh.load_state(truncated).ok());
}

}  // namespace
}  // namespace r2r
