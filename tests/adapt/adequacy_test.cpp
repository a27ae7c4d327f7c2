// The model-adequacy analysis (§11): the noise floor, σ from the pre-flux, the residual's structure and the
// monitor's condition on constructed sequences, including NaN, which never raises it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "r2r/adapt/adequacy.hpp"
#include "r2r/adapt/cost.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/control/smoothstep.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/plant_theta.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

constexpr double kFs = 100e3;
constexpr int kN = 800;

TEST(Adequacy, NoiseFloorIsSigmaSquaredTimesWindowPlusQuantisation) {
  EXPECT_DOUBLE_EQ(noise_floor(1e-3, 0.0, kN, kFs), 1e-6 * 800 / 1e5);  // 8e-9 A²·s
  const double step = 2.0 / 4096;  // 12 bits over ±1 A
  EXPECT_DOUBLE_EQ(noise_floor(0.0, step, kN, kFs), step * step / 12 * 800 / 1e5);
  EXPECT_TRUE(std::isnan(noise_floor(-1.0, 0.0, kN, kFs)));
  EXPECT_TRUE(std::isnan(noise_floor(std::nan(""), 0.0, kN, kFs)));
}

// The pre-flux current of a held-open armature: a smooth build-up (here 0.1 A · s(t/t_p)).
std::vector<double> smooth_preflux(int n) {
  std::vector<double> i(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) i[static_cast<std::size_t>(k)] = 0.1 * smoothstep(k / 200.0)[0];
  return i;
}

TEST(Adequacy, SigmaFromThePrefluxSecondDifferences) {
  std::vector<double> i = smooth_preflux(200);
  // The smooth part alone leaves a few µA (its second differences, 0.1 A·s''·(1/200)²): two decades below the
  // paper-noise σ of 0.5 mA, so it adds (5 µA/0.5 mA)² = 1e-4 to the estimated σ².
  EXPECT_LT(estimate_sigma(i, 0, 200), 1e-5);
  std::mt19937_64 gen(42);
  std::normal_distribution<double> n(0.0, 1e-3);
  for (double& x : i) x += n(gen);
  EXPECT_NEAR(estimate_sigma(i, 0, 200), 1e-3, 0.15e-3);  // 200 samples: ±5 % standard error
  i[17] = std::nan("");
  EXPECT_TRUE(std::isnan(estimate_sigma(i, 0, 200)));
  EXPECT_TRUE(std::isnan(estimate_sigma(i, 0, 2)));
}

TEST(Adequacy, ResidualStructureNamesTheCause) {
  std::vector<double> y2(kN), u(kN), i(kN);
  for (int k = 0; k < kN; ++k) {
    const auto s = static_cast<std::size_t>(k);
    const double t = k / kFs;
    y2[s] = 0.3 * smoothstep(t / 8e-3)[0] + 0.05 * std::sin(2000 * t);
    u[s] = 50.0 * y2[s] + 20.0 * std::cos(900 * t);  // ẋ3 = u − R ŷ2 = 20 cos(900 t)
  }
  // An eddy loop: i = ŷ2 + θ10 ẋ3.
  for (std::size_t s = 0; s < i.size(); ++s) i[s] = y2[s] + 1e-3 * (u[s] - 50.0 * y2[s]);
  ResidualStructure r = residual_structure(i, y2, u, 50.0);
  EXPECT_STREQ(r.regressor, "flux_rate");
  EXPECT_NEAR(r.correlation, 1.0, 1e-9);
  // A gain error: i = 1.02 ŷ2.
  for (std::size_t s = 0; s < i.size(); ++s) i[s] = 1.02 * y2[s];
  r = residual_structure(i, y2, u, 50.0);
  EXPECT_STREQ(r.regressor, "current");
  EXPECT_NEAR(r.correlation, 1.0, 1e-9);
  // An offset of 5 mA.
  for (std::size_t s = 0; s < i.size(); ++s) i[s] = y2[s] + 5e-3;
  r = residual_structure(i, y2, u, 50.0);
  EXPECT_STREQ(r.regressor, "offset");
  EXPECT_NEAR(r.correlation, 1.0, 1e-12);
  i[3] = std::nan("");
  EXPECT_STREQ(residual_structure(i, y2, u, 50.0).regressor, "none");
}

TEST(Adequacy, AResidualThatAChangeOfThetaRemovesIsLabelledTheta) {
  // The model's own directions ∂ŷ2/∂θ̂ (two made-up columns here). A residual in their span is what the strategy
  // could still remove, a strategy that has not converged on an in-class plant: "theta", whatever else it
  // resembles (here the flux rate, as it was labelled before). An eddy loop's residual at a converged compromise
  // is orthogonal to them: still flux_rate.
  std::vector<double> y2(kN), u(kN), i(kN), dirs(2 * kN);
  for (int k = 0; k < kN; ++k) {
    const auto s = static_cast<std::size_t>(k);
    const double t = k / kFs;
    y2[s] = 0.3 * smoothstep(t / 8e-3)[0] + 0.05 * std::sin(2000 * t);
    u[s] = 50.0 * y2[s] + 20.0 * std::cos(900 * t);
    dirs[s] = std::sin(3100 * t);
    dirs[kN + s] = 20.0 * std::cos(900 * t) + 30.0 * std::sin(5000 * t);
  }
  for (int k = 0; k < kN; ++k) {
    const auto s = static_cast<std::size_t>(k);
    i[s] = y2[s] + 1e-3 * dirs[s] + 1e-4 * dirs[kN + s];
  }
  ResidualStructure r = residual_structure(i, y2, u, 50.0);
  EXPECT_STREQ(r.regressor, "flux_rate") << r.correlation;  // without the directions, as it was labelled
  r = residual_structure(i, y2, u, 50.0, dirs);
  EXPECT_STREQ(r.regressor, "theta");
  EXPECT_NEAR(r.correlation, 1.0, 1e-9);
  // The eddy loop's residual with the directions' share of it removed (what a converged strategy leaves).
  const std::size_t n = i.size();
  std::vector<double> e(n);
  for (std::size_t k = 0; k < n; ++k) e[k] = 1e-3 * (u[k] - 50.0 * y2[k]);
  for (std::size_t c = 0; c < 2; ++c) {  // Gram–Schmidt against each column (they are nearly orthogonal)
    double dot = 0, norm = 0;
    for (std::size_t k = 0; k < n; ++k) dot += e[k] * dirs[c * n + k], norm += dirs[c * n + k] * dirs[c * n + k];
    for (std::size_t k = 0; k < n; ++k) e[k] -= dot / norm * dirs[c * n + k];
  }
  for (std::size_t s = 0; s < i.size(); ++s) i[s] = y2[s] + e[s];
  r = residual_structure(i, y2, u, 50.0, dirs);
  EXPECT_STREQ(r.regressor, "flux_rate") << r.correlation;
  // Directions of another length, or not finite: ignored.
  EXPECT_STRNE(residual_structure(i, y2, u, 50.0, std::vector<double>(kN + 1, 1.0)).regressor, "theta");
}

struct Feed {
  std::vector<double> i = smooth_preflux(kN), y2 = smooth_preflux(kN), u = std::vector<double>(kN, 1.0);
};

TEST(Adequacy, MonitorRaisesOnceAfterWarmupAndClearsWithHysteresis) {
  AdequacyOptions o;
  o.sigma = 1e-3;  // J_noise = 8e-9
  o.factor = 10;
  o.window = 20;
  o.warmup = 100;
  AdequacyMonitor m(o, kFs, 200);
  Feed f;
  const double J_noise = 8e-9;
  int raised = 0;
  std::int64_t op = 0;
  // 300 operations at the floor (±5 %, as J of white noise over 800 samples): never.
  for (int k = 0; k < 300; ++k) {
    const AdequacyState& s = m.observe(++op, J_noise * (1.0 + 0.05 * std::sin(k)), f.i, f.y2, f.u, 50.0, 0.0);
    EXPECT_FALSE(s.inadequate);
    EXPECT_NEAR(s.J_noise, J_noise, 1e-20);
  }
  // A compromise 20× above the floor: raised once, when the whole window is above (the window's lowest J).
  std::int64_t raised_at = 0;
  for (int k = 0; k < 100; ++k) {
    const AdequacyState& s = m.observe(++op, 20 * J_noise, f.i, f.y2, f.u, 50.0, 0.0);
    if (s.raised) ++raised, raised_at = op;
  }
  EXPECT_EQ(raised, 1);
  EXPECT_EQ(raised_at, 300 + 20);  // the 20th high operation pushes the last floor value out of the window
  EXPECT_TRUE(m.state().inadequate);
  EXPECT_EQ(m.state().since, raised_at);
  EXPECT_NEAR(m.state().ratio, 20.0, 1e-9);
  // 7× the floor: inside the hysteresis band (below k, above k/2): stays raised. At 2×: cleared, once.
  for (int k = 0; k < 30; ++k) EXPECT_TRUE(m.observe(++op, 7 * J_noise, f.i, f.y2, f.u, 50.0, 0.0).inadequate);
  int cleared = 0;
  for (int k = 0; k < 30; ++k) cleared += m.observe(++op, 2 * J_noise, f.i, f.y2, f.u, 50.0, 0.0).cleared;
  EXPECT_EQ(cleared, 1);
  EXPECT_FALSE(m.state().inadequate);
}

TEST(Adequacy, AJStillFallingIsNotConvergedAndOneThatStopsAboveTheFloorIsInadequate) {
  // The adaptation on its way: J from 1e5× the floor, halving every 15 operations (×2.5 per window of 20), is
  // above the threshold well past the warm-up (until operation ~199) yet never raised: converging. When it stops
  // at 20× the floor, the lowest J stops falling, and the condition is raised once the window's J_low is a
  // window old.
  AdequacyOptions o;
  o.sigma = 1e-3;  // J_noise = 8e-9
  o.window = 20;
  o.warmup = 100;
  AdequacyMonitor m(o, kFs, 200);
  Feed f;
  const double J_noise = 8e-9;
  std::int64_t op = 0;
  int converging_above = 0;
  for (; op < 180;) {
    ++op;
    const double J = J_noise * 1e5 * std::pow(2.0, -static_cast<double>(op) / 15.0);
    const AdequacyState& s = m.observe(op, J, f.i, f.y2, f.u, 50.0, 0.0);
    EXPECT_FALSE(s.inadequate) << "operation " << op;
    if (op > o.warmup && s.ratio > o.factor) {
      EXPECT_TRUE(s.converging) << "operation " << op;
      ++converging_above;
    }
  }
  EXPECT_GT(converging_above, 70);
  std::int64_t raised_at = 0;
  for (int k = 0; k < 60; ++k) {
    const AdequacyState& s = m.observe(++op, 20 * J_noise, f.i, f.y2, f.u, 50.0, 0.0);
    if (s.raised) raised_at = op;
  }
  EXPECT_FALSE(m.state().converging);
  EXPECT_TRUE(m.state().inadequate);
  // The plateau began at 181: J_low stops falling there, and a window later it is not below half its old value.
  EXPECT_GT(raised_at, 180);
  EXPECT_LE(raised_at, 181 + o.window + 1);
  // converging_factor .inf: the condition as before, raised on the falling J after the warm-up.
  o.converging_factor = std::numeric_limits<double>::infinity();
  AdequacyMonitor old(o, kFs, 200);
  std::int64_t old_raised = 0;
  for (std::int64_t k = 1; k <= 180 && old_raised == 0; ++k)
    if (old.observe(k, J_noise * 1e5 * std::pow(2.0, -static_cast<double>(k) / 15.0), f.i, f.y2, f.u, 50.0, 0.0)
            .raised)
      old_raised = k;
  EXPECT_EQ(old_raised, o.warmup + 1);
}

TEST(Adequacy, NothingDuringWarmupAndNothingOnNaN) {
  AdequacyOptions o;
  o.sigma = 1e-3;
  o.window = 5;
  o.warmup = 50;
  AdequacyMonitor m(o, kFs, 200);
  Feed f;
  for (std::int64_t op = 1; op <= 50; ++op) EXPECT_FALSE(m.observe(op, 1.0, f.i, f.y2, f.u, 50.0, 0.0).inadequate);
  AdequacyMonitor n(o, kFs, 200);
  for (std::int64_t op = 1; op <= 200; ++op) {
    const AdequacyState& s = n.observe(op, std::nan(""), f.i, f.y2, f.u, 50.0, 0.0);
    EXPECT_FALSE(s.inadequate);
    EXPECT_TRUE(std::isnan(s.ratio));
  }
  // Estimated σ, but every sample NaN: no floor, no alarm.
  AdequacyOptions e = o;
  e.sigma = std::nan("");
  AdequacyMonitor q(e, kFs, 200);
  std::vector<double> bad(kN, std::nan(""));
  for (std::int64_t op = 1; op <= 200; ++op) EXPECT_FALSE(q.observe(op, 1.0, bad, f.y2, f.u, 50.0, 0.0).inadequate);
}

TEST(Adequacy, EstimatedSigmaSetsTheFloor) {
  AdequacyOptions o;  // σ estimated
  o.window = 10;
  o.warmup = 0;
  AdequacyMonitor m(o, kFs, 200);
  Feed f;
  std::mt19937_64 gen(7);
  std::normal_distribution<double> n(0.0, 2e-3);
  for (double& x : f.i) x += n(gen);
  const AdequacyState& s = m.observe(1, 3.2e-8, f.i, f.y2, f.u, 50.0, 0.0);
  EXPECT_TRUE(s.sigma_estimated);
  EXPECT_NEAR(s.sigma, 2e-3, 0.3e-3);
  EXPECT_NEAR(s.J_noise, 3.2e-8, 0.9e-8);  // (2 mA)²·800/f_s
}

// `f` with white noise of `sigma` on its first 200 samples (the pre-flux the monitor estimates σ from).
Feed noisy_preflux(double sigma, std::uint64_t seed) {
  Feed f;
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> n(0.0, sigma);
  for (int k = 0; k < 200; ++k) f.i[static_cast<std::size_t>(k)] += n(gen);
  return f;
}

TEST(Adequacy, NoisierPrefluxSamplesNeverClearARaisedCondition) {
  // A driver that adds noise to its pre-flux samples (§11: σ is estimated from them) once the condition is
  // raised: 1 mA, J 100× its floor, raised; then 50 mA, which made J_noise 2500× larger and cleared it. Now the
  // estimate is bounded by sigma_max (10 mA), the condition is judged with σ at its raising, and the jump raises
  // the noise warning once. Without a ceiling (.inf) the jump from the reference says so. Only a lower J clears.
  for (const double ceiling : {0.01, std::numeric_limits<double>::infinity()}) {
    AdequacyOptions o;  // σ estimated
    o.window = 10;
    o.warmup = 10;
    o.sigma_max = ceiling;
    AdequacyMonitor m(o, kFs, 200);
    const double J = 100 * 8e-9;  // 100 × (1 mA)²·800/f_s
    std::int64_t op = 0;
    const Feed plain;
    const auto feed = [&](double sigma, double J_op) -> const AdequacyState& {
      ++op;
      const Feed f = noisy_preflux(sigma, static_cast<std::uint64_t>(op));
      return m.observe(op, J_op, f.i, plain.y2, plain.u, 50.0, 0.0);
    };
    for (int k = 0; k < 30; ++k) feed(1e-3, J);
    ASSERT_TRUE(m.state().inadequate);
    EXPECT_FALSE(m.state().sigma_suspect);
    EXPECT_NEAR(m.state().sigma_reference, 1e-3, 0.2e-3);
    int cleared = 0, suspect_raised = 0;
    for (int k = 0; k < 40; ++k) {
      const AdequacyState& s = feed(50e-3, J);
      cleared += s.cleared, suspect_raised += s.sigma_suspect_raised;
    }
    EXPECT_EQ(cleared, 0) << "ceiling " << ceiling;
    EXPECT_TRUE(m.state().inadequate);
    EXPECT_EQ(suspect_raised, 1);
    EXPECT_TRUE(m.state().sigma_suspect);
    EXPECT_STREQ(m.state().sigma_reason, std::isinf(ceiling) ? "jumped from the reference" : "above sigma_max");
    EXPECT_NEAR(m.state().sigma_estimate, 50e-3, 8e-3);
    EXPECT_NEAR(m.state().sigma, 1e-3, 0.2e-3);  // judged with σ at the raising
    EXPECT_NEAR(m.state().ratio, 100, 30);
    // J at its floor: cleared (a jump of σ never clears, a lower J does).
    for (int k = 0; k < 20; ++k) cleared += feed(50e-3, 8e-9).cleared;
    EXPECT_EQ(cleared, 1);
    EXPECT_FALSE(m.state().inadequate);
  }
}

TEST(Adequacy, AnEstimateOutsideItsBoundsIsUsedWithinThemAndSaidToBeSuspect) {
  AdequacyOptions o;
  o.window = 5;
  o.warmup = 0;
  o.sigma_min = 2e-3;
  AdequacyMonitor m(o, kFs, 200);
  const AdequacyState& s = m.observe(1, 1e-9, noisy_preflux(0.5e-3, 1).i, Feed{}.y2, Feed{}.u, 50.0, 0.0);
  EXPECT_NEAR(s.sigma_estimate, 0.5e-3, 0.1e-3);
  EXPECT_EQ(s.sigma, 2e-3);
  EXPECT_NEAR(s.J_noise, 3.2e-8, 1e-20);  // (2 mA)²·800/f_s
  EXPECT_TRUE(s.sigma_suspect && s.sigma_suspect_raised);
  EXPECT_STREQ(s.sigma_reason, "below sigma_min");
  // A configured σ is not bounded: the bounds are for estimates only.
  AdequacyOptions c = o;
  c.sigma = 0.5e-3;
  AdequacyMonitor n(c, kFs, 200);
  EXPECT_EQ(n.observe(1, 1e-9, Feed{}.i, Feed{}.y2, Feed{}.u, 50.0, 0.0).sigma, 0.5e-3);
  EXPECT_FALSE(n.state().sigma_suspect);
}

// J of θ's flat profile played on `rho` with an eddy loop of `epsilon` (0: none), θ the plant's own (θ10 = ε/R):
// the model describes the plant exactly, so J is the floor the hold of the voltage leaves. Noise-free sensor.
struct Floor {
  double J = 0.0;
  double hold = 0.0;  // hold_floor() of the profile
};
Floor floor_of(const Rho& rho, double epsilon) {
  const Timeline tl;
  SimOptions options;
  options.effects.dynamics.eddy_epsilon = epsilon;
  const Theta theta = plant_theta(rho, options.effects);
  FlatController fc(tl, SupplyLimits{});
  Profile profile;
  EXPECT_TRUE(fc.compute(theta, &profile).ok());
  SimulatedRelay plant(rho, tl, PullIn{}, options);
  Capture c;
  EXPECT_TRUE(plant.execute(profile.u, 1, &c).ok);
  return {cost_im(c.i.data(), profile.y2_hat.data(), c.i.size(), tl.f_s),
          hold_floor(profile.u, theta(Theta::kEddy), theta(7), tl.f_s)};
}

TEST(Adequacy, TheHoldFloorIsWhatTheExtendedModelLeavesOfJOnAPlantItDescribes) {
  // 10 random devices × ε ∈ {0.02, 0.05, 0.1}: J at the true θ minus the same device's J without the eddy loop
  // (the §3 floor, 1e-13..1e-12 A²·s) is the hold floor to within 15 % (the two errors are not independent:
  // their cross term is what is left).
  double lo = 1.0, hi = 1.0;
  for (std::uint64_t dev = 0; dev < 10; ++dev) {
    const Rho rho = device_rho(7, dev);
    const Floor plain = floor_of(rho, 0.0);
    EXPECT_EQ(plain.hold, 0.0);
    EXPECT_LT(plain.J, 1e-12) << "device " << dev;
    for (double eps : {0.02, 0.05, 0.1}) {
      const Floor f = floor_of(rho, eps);
      const double ratio = (f.J - plain.J) / f.hold;
      lo = std::min(lo, ratio), hi = std::max(hi, ratio);
      EXPECT_NEAR(ratio, 1.0, 0.15) << "device " << dev << " epsilon " << eps << " J " << f.J
                                                      << " hold " << f.hold << " plain " << plain.J;
    }
  }
  std::printf("(J - J without the eddy loop) / hold floor: %.3f..%.3f\n", lo, hi);
  EXPECT_TRUE(std::isnan(hold_floor(std::vector<double>(3, 1.0), std::nan(""), 50.0, kFs)));
  EXPECT_EQ(hold_floor(std::vector<double>{0.0, 24.0}, 0.0, 50.0, kFs), 0.0);
}

TEST(Adequacy, OptionsValidateNamingTheKey) {
  AdequacyOptions o;
  EXPECT_EQ(o.validate(), "");
  o.factor = 1.0;
  EXPECT_NE(o.validate().find("factor: must be > 1"), std::string::npos) << o.validate();
  o.factor = 10;
  o.window = 0;
  EXPECT_NE(o.validate().find("window:"), std::string::npos);
  o.window = 5;
  o.sigma = -1;
  EXPECT_NE(o.validate().find("sigma:"), std::string::npos);
  o.sigma = std::nan("");
  o.converging_factor = 1.0;
  EXPECT_NE(o.validate().find("converging_factor: must be > 1"), std::string::npos) << o.validate();
  o.converging_factor = 2.0;
  o.sigma_min = -1;
  EXPECT_NE(o.validate().find("sigma_min: must be >= 0"), std::string::npos) << o.validate();
  o.sigma_min = 0.02;
  EXPECT_NE(o.validate().find("sigma_max: must be >= sigma_min"), std::string::npos) << o.validate();
  o.sigma_min = 0;
  o.sigma_max = std::nan("");
  EXPECT_NE(o.validate().find("sigma_max: must be > 0"), std::string::npos) << o.validate();
  o.sigma_max = std::numeric_limits<double>::infinity();
  o.sigma_jump = 1.0;
  EXPECT_EQ(o.validate(), "sigma_jump: must be > 1 (an estimate this factor from the reference is suspect), got 1\n");
}

}  // namespace
}  // namespace r2r
