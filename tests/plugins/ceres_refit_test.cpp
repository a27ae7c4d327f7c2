// The `ceres` strategy's per-operation refit in closed loop (plugins/ceres/README.md, "The refit"): once the fit
// explains the data the next operations keep it without a solve and still track to the floor; a time limit per
// turn keeps the best θ̂ known and says so in the saved state (fit_status, time_limited); bad options are refused
// naming the option. Counted in fits and states, never in seconds.
#include <cstdio>
#include <sstream>
#include <string>

#include "../strategies/device_loop.hpp"

namespace r2r {
namespace {

// The integer of `key` in the strategy's saved state; -1 when absent.
std::int64_t state_integer(StrategyInstance& s, const std::string& key) {
  std::string bytes;
  EXPECT_TRUE(s.save_state(&bytes).ok());
  std::istringstream in(bytes);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(key + " ", 0) == 0) return std::stoll(line.substr(key.size() + 1));
  return -1;
}

Config extended(std::uint64_t device, const std::string& options = "") {
  Config c = test::device_config(device, Mapping::stops, "ceres", options);
  c.model.eddy = true;
  return c;
}

TEST(CeresRefit, AnIdentifiedDeviceIsKeptWithoutASolveAndStillTracks) {
  for (std::uint64_t d : {0, 4}) {
    const Config c = extended(d);
    std::unique_ptr<DeviceRun> run = test::device_run(c, test::make_strategy(c));
    int fitted = 0, kept = 0;
    double worst_late = 0.0;
    for (int k = 1; k <= 30; ++k) {
      OperationRecord rec;
      ASSERT_TRUE(run->step(&rec).ok());
      const std::int64_t status = state_integer(run->strategy(), "fit_status");
      fitted += status == 1 ? 1 : 0;
      kept += status == 2 ? 1 : 0;
      if (k > 20) worst_late = std::max(worst_late, test::ranked(rec.metrics.nrmse_z));
    }
    std::printf("device %llu: %d of 30 operations refitted, %d kept; worst NRMSE_z of 21..30 %.2e\n",
                static_cast<unsigned long long>(d), fitted, kept, worst_late);
    EXPECT_GE(kept, 20) << "device " << d;
    EXPECT_EQ(fitted + kept, 30) << "device " << d;
    EXPECT_LE(worst_late, 1e-4) << "device " << d;
    EXPECT_EQ(state_integer(run->strategy(), "time_limited"), 0);
    EXPECT_EQ(state_integer(run->strategy(), "failed_fits"), 0);
  }
}

TEST(CeresRefit, ATimeLimitKeepsTheBestThetaAndSaysSo) {
  // A limit no fit can meet: every turn stops before its first solve and keeps its start (θ_nom in θ1..θ9, the
  // warm start x = 1 in θ10: the best θ̂ the fit knows), with fit_status 3 (time_limit) and the count in the
  // saved state; no ask is ever non-finite.
  const Config c = extended(0, "time_limit: 1.0e-9\n");
  std::unique_ptr<DeviceRun> run = test::device_run(c, test::make_strategy(c));
  const Theta nominal = run->strategy().problem().theta_nominal;
  for (int k = 1; k <= 3; ++k) {
    OperationRecord rec;
    ASSERT_TRUE(run->step(&rec).ok());
    EXPECT_EQ(state_integer(run->strategy(), "fit_status"), 3) << "operation " << k;
    Theta ask;
    ASSERT_TRUE(run->strategy().ask(&ask).ok());
    for (int j = 1; j <= Theta::kSize; ++j) {
      EXPECT_TRUE(std::isfinite(ask(j))) << "theta" << j;
      if (j != 7 && j != Theta::kEddy) {
        EXPECT_EQ(ask(j), nominal(j)) << "theta" << j << ", operation " << k;
      }
    }
  }
  EXPECT_EQ(state_integer(run->strategy(), "time_limited"), 3);
  // A limit a fit can meet changes nothing it asks: the strategy is the same as without one.
  const Config generous = extended(0, "time_limit: 1000\n");
  const std::vector<OperationRecord> a = test::run_device(generous, 3), b = test::run_device(extended(0), 3);
  for (std::size_t k = 0; k < a.size(); ++k)
    for (int j = 1; j <= Theta::kSize; ++j) EXPECT_EQ(a[k].theta_used(j), b[k].theta_used(j)) << "theta" << j;
}

TEST(CeresRefit, BadRefitOptionsAreRefusedNamingTheOption) {
  for (const char* bad : {"jacobian: forward\n", "refit_above: 0.5\n", "refit_above: .nan\n", "time_limit: -1\n",
                          "time_limit: .inf\n"}) {
    const std::string options = bad;
    const std::string key = options.substr(0, options.find(':'));
    try {
      test::make_strategy(extended(0, options));
      ADD_FAILURE() << "accepted " << options;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(test::make_strategy(extended(0, "{jacobian: central, refit_above: 0, time_limit: 0.05}")));
}

}  // namespace
}  // namespace r2r
