// The `ceres` fit's fast refit (plugins/ceres): the tangent Jacobian of one dual-number integration against
// central differences of the simulator, the fit it drives against the fit central differences drive, the kept
// start, and the time limit (a deadline already past: what the fit keeps, not how long it took).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "current_fit.hpp"
#include "model_jacobian.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/control/measurement_chain.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

using plugins::FitData;
using plugins::FitModel;
using plugins::FitResult;
using plugins::FitSettings;

// The model the strategy fits under `stops` with the extended model: θ1..θ6, θ8, θ9, θ10 free, bounds [0.5, 2]
// (θ10: [0, 4] units of 1e-3 S), the stop boxes split at the geometric mean as plugins/ceres does.
FitModel stops_model() {
  FitModel m;
  m.theta_nominal = theta_of(Rho::nominal());
  m.theta_nominal(Theta::kEddy) = 0.0;
  for (int j = 1; j <= 9; ++j) m.scale(j) = m.theta_nominal(j);
  m.scale(Theta::kEddy) = 1e-3;
  m.free = {1, 2, 3, 4, 5, 6, 8, 9, 10};
  for (int j : m.free) {
    m.lower.push_back(j == 10 ? 0.0 : 0.5);
    m.upper.push_back(j == 10 ? 4.0 : 2.0);
  }
  const double split = std::sqrt(m.theta_nominal(8) * m.theta_nominal(9));
  m.upper[7] = std::min(m.upper[7], split / m.theta_nominal(9));
  m.lower[6] = std::max(m.lower[6], split / m.theta_nominal(8) * (1.0 + 1e-9));
  return m;
}

// One operation of seed-1 device `index` (the plant of §2 with the eddy loop ε) under the profile of θ_nom, or
// under the device's own (`own`: what the loop plays once identified, the armature landing on its stop).
FitData operation_of(std::uint64_t index, double epsilon, bool own = false) {
  Profile profile;
  Theta asked = theta_of(own ? device_rho(1, index) : Rho::nominal());
  if (own) asked(Theta::kEddy) = epsilon / device_rho(1, index).R;
  FlatController(Timeline{}, SupplyLimits{}).compute(asked, &profile);
  SimOptions o;
  o.effects.dynamics.eddy_epsilon = epsilon;
  SimulatedRelay plant(device_rho(1, index), Timeline{}, PullIn{}, o);
  Capture c;
  EXPECT_TRUE(plant.execute(profile.u, 1, &c).ok);
  return {profile.u, c.i, c.R_hat};
}

// x of the device itself (its θ over the model's scale), the truth the fit should find.
std::vector<double> truth_of(const FitModel& m, std::uint64_t index, double epsilon) {
  const Rho rho = device_rho(1, index);
  Theta th = theta_of(rho);
  th(Theta::kEddy) = epsilon / rho.R;
  std::vector<double> x;
  for (int j : m.free) x.push_back(th(j) / m.scale(j));
  return x;
}

TEST(CeresFit, TangentJacobianMatchesCentralDifferencesOfTheSimulator) {
  const FitModel m = stops_model();
  const int n = static_cast<int>(m.free.size());
  for (std::uint64_t d : {0, 3}) {
    for (double epsilon : {0.0, 0.05}) {
     for (bool own : {false, true}) {
      const FitData data = operation_of(d, epsilon, own);
      const int N = static_cast<int>(data.i.size());
      // Off the truth (where the fit works) and at θ10 > 0, so that every term of the model is exercised.
      std::vector<double> x = truth_of(m, d, epsilon);
      for (int k = 0; k < n; ++k) x[static_cast<std::size_t>(k)] *= 1.0 + 0.01 * ((k % 3) - 1);
      x[8] = std::max(x[8], 0.5);
      std::vector<double> J(static_cast<std::size_t>(N * n)), current;
      ASSERT_TRUE(plugins::model_jacobian(m, x, data, N, 1, J.data(), &current)) << "device " << d;
      std::vector<double> i0;
      ASSERT_TRUE(plugins::model_current(m, x, data, 1, &i0));
      double e2 = 0.0, i2 = 0.0;  // the dual numbers' values are the simulator's current
      for (int k = 0; k < N; ++k) {
        e2 += (current[static_cast<std::size_t>(k)] - i0[static_cast<std::size_t>(k)]) *
              (current[static_cast<std::size_t>(k)] - i0[static_cast<std::size_t>(k)]);
        i2 += i0[static_cast<std::size_t>(k)] * i0[static_cast<std::size_t>(k)];
      }
      EXPECT_LE(std::sqrt(e2 / i2), 1e-8) << "device " << d << ", epsilon " << epsilon;
      // Central differences of the simulator, column by column.
      std::vector<double> F(static_cast<std::size_t>(N * n));
      double norm2 = 0.0;
      for (int j = 0; j < n; ++j) {
        const double h = 1e-6 * std::max(1.0, std::abs(x[static_cast<std::size_t>(j)]));
        std::vector<double> xp = x, xm = x, ip, im;
        xp[static_cast<std::size_t>(j)] += h;
        xm[static_cast<std::size_t>(j)] -= h;
        ASSERT_TRUE(plugins::model_current(m, xp, data, 1, &ip));
        ASSERT_TRUE(plugins::model_current(m, xm, data, 1, &im));
        for (int k = 0; k < N; ++k) {
          const auto at = static_cast<std::size_t>(k * n + j);
          F[at] = (ip[static_cast<std::size_t>(k)] - im[static_cast<std::size_t>(k)]) / (2.0 * h);
          norm2 += F[at] * F[at];
        }
      }
      // Each column to 1e-4 of itself, or, where a column is itself at the level of the differences' noise (θ9
      // while the armature has not reached its closed stop: x1 = θ9 enters only at the arrival; θ2, the barely
      // visible damping), to 1e-7 of the whole Jacobian.
      for (int j = 0; j < n; ++j) {
        double diff2 = 0.0, col2 = 0.0;
        for (int k = 0; k < N; ++k) {
          const auto at = static_cast<std::size_t>(k * n + j);
          diff2 += (J[at] - F[at]) * (J[at] - F[at]);
          col2 += F[at] * F[at];
        }
        const double rel = std::sqrt(diff2 / col2), of_all = std::sqrt(diff2 / norm2);
        std::printf("device %llu, epsilon %.2f, %s profile, theta%d: |J_t - J_c| = %.2e of the column (%.2e of |J|), column "
                    "%.2e of |J|\n",
                    static_cast<unsigned long long>(d), epsilon, own ? "own" : "nominal",
                    m.free[static_cast<std::size_t>(j)], rel, of_all,
                    std::sqrt(col2 / norm2));
        EXPECT_TRUE(rel <= 1e-4 || of_all <= 1e-7) << "device " << d << ", epsilon " << epsilon << ", own "
                                                    << own << ", theta" << m.free[static_cast<std::size_t>(j)];
      }
     }
    }
  }
}

TEST(CeresFit, TangentFitFindsTheDeviceAsTheCentralFitDoes) {
  const FitModel m = stops_model();
  for (std::uint64_t d : {0, 2}) {
    const std::vector<FitData> window{operation_of(d, 0.05)};
    const std::vector<double> start(m.free.size(), 1.0);
    FitSettings tangent, central;
    central.jacobian = plugins::FitJacobian::central;
    const FitResult a = plugins::fit_current(m, tangent, window, start);
    const FitResult b = plugins::fit_current(m, central, window, start);
    ASSERT_TRUE(a.ok) << a.message;
    ASSERT_TRUE(b.ok) << b.message;
    std::printf("device %llu: relative residual tangent %.2e (%d iterations), central %.2e (%d iterations)\n",
                static_cast<unsigned long long>(d), a.relative_residual, a.iterations, b.relative_residual,
                b.iterations);
    EXPECT_LE(a.relative_residual, 1e-6) << "device " << d;
    EXPECT_TRUE(a.refitted);
    const std::vector<double> truth = truth_of(m, d, 0.05);
    for (std::size_t k = 0; k < m.free.size(); ++k) {
      // The damping is barely visible in one operation, and θ9 (x1 of the closed stop) only once the armature
      // has reached that stop in the window.
      if (m.free[k] == 2 || m.free[k] == 9) continue;
      EXPECT_NEAR(a.x[k] / truth[k], 1.0, 1e-4) << "device " << d << ", theta" << m.free[k];
    }
  }
}

// With a current sensor between the coil and the samples (the plant's own, plant/current_sensor.hpp: a separate
// implementation of the same stages), the model read through the problem's sensor (measurement_chain.hpp) finds
// the device as it does on the coil's current, and its Jacobian is still the derivative of what it returns; the
// same fit with the sensor left out of the model does not find it.
TEST(CeresFit, ThroughTheSensorTheFitFindsTheDeviceTheSensorWouldHide) {
  CurrentSensorOptions plant_sensor;
  plant_sensor.gain = 0.98;
  plant_sensor.offset = 2e-3;  // A
  plant_sensor.cutoff = 20e3;  // Hz
  plant_sensor.delay = 1;      // samples
  MeasurementChainOptions chain;
  chain.current_sensor = {plant_sensor.gain, plant_sensor.offset, plant_sensor.cutoff, 1, 0.7071067811865476, 1.0};
  FitModel sensed = stops_model();
  sensed.sensor.emplace(chain, Timeline{}, SupplyLimits{});
  const FitModel coil = stops_model();
  const double epsilon = 0.05;
  for (std::uint64_t d : {0, 2}) {
    const Rho rho = device_rho(1, d);
    Profile profile;
    FlatController(Timeline{}, SupplyLimits{}).compute(theta_of(Rho::nominal()), &profile);
    SimOptions o;
    o.effects.dynamics.eddy_epsilon = epsilon;
    o.effects.current_sensor = plant_sensor;
    SimulatedRelay plant(rho, Timeline{}, PullIn{}, o);
    Capture c;
    ASSERT_TRUE(plant.execute(profile.u, 1, &c).ok);
    const FitData data{profile.u, c.i, rho.R};  // the coil's R (the pipeline's R̂ through the chain)
    const std::vector<double> truth = truth_of(sensed, d, epsilon);

    // The model at the truth reads what the plant's sensor read, to the integrators' agreement.
    std::vector<double> at_truth;
    ASSERT_TRUE(plugins::model_current(sensed, truth, data, 1, &at_truth));
    double e2 = 0.0, i2 = 0.0;
    for (std::size_t k = 0; k < at_truth.size(); ++k) {
      e2 += (at_truth[k] - c.i[k]) * (at_truth[k] - c.i[k]);
      i2 += c.i[k] * c.i[k];
    }
    EXPECT_LE(std::sqrt(e2 / i2), 1e-6) << "device " << d;

    // The tangent Jacobian through the sensor against central differences of the sensed current (θ1, θ3, θ10),
    // off the truth as in TangentJacobianMatchesCentralDifferencesOfTheSimulator.
    const int N = static_cast<int>(data.i.size()), n = static_cast<int>(sensed.free.size());
    std::vector<double> x = truth;
    for (int k = 0; k < n; ++k) x[static_cast<std::size_t>(k)] *= 1.0 + 0.01 * ((k % 3) - 1);
    std::vector<double> J(static_cast<std::size_t>(N * n)), current;
    ASSERT_TRUE(plugins::model_jacobian(sensed, x, data, N, 1, J.data(), &current));
    for (int j : {0, 2, 8}) {
      const double h = 1e-6 * std::max(1.0, std::abs(x[static_cast<std::size_t>(j)]));
      std::vector<double> xp = x, xm = x, ip, im;
      xp[static_cast<std::size_t>(j)] += h;
      xm[static_cast<std::size_t>(j)] -= h;
      ASSERT_TRUE(plugins::model_current(sensed, xp, data, 1, &ip));
      ASSERT_TRUE(plugins::model_current(sensed, xm, data, 1, &im));
      double diff2 = 0.0, col2 = 0.0;
      for (int k = 0; k < N; ++k) {
        const double f = (ip[static_cast<std::size_t>(k)] - im[static_cast<std::size_t>(k)]) / (2.0 * h);
        const double t = J[static_cast<std::size_t>(k * n + j)];
        diff2 += (t - f) * (t - f);
        col2 += f * f;
      }
      EXPECT_LE(std::sqrt(diff2 / col2), 1e-4) << "device " << d << ", theta" << sensed.free[static_cast<std::size_t>(j)];
    }

    const std::vector<double> start(sensed.free.size(), 1.0);
    const FitResult with = plugins::fit_current(sensed, FitSettings{}, {data}, start);
    const FitResult without = plugins::fit_current(coil, FitSettings{}, {data}, start);
    ASSERT_TRUE(with.ok) << with.message;
    ASSERT_TRUE(without.ok) << without.message;
    double worst_with = 0.0, worst_without = 0.0;
    for (std::size_t k = 0; k < sensed.free.size(); ++k) {
      if (sensed.free[k] == 2 || sensed.free[k] == 9) continue;  // barely visible in one operation (above)
      worst_with = std::max(worst_with, std::abs(with.x[k] / truth[k] - 1.0));
      worst_without = std::max(worst_without, std::abs(without.x[k] / truth[k] - 1.0));
    }
    std::printf("device %llu: residual with the sensor %.2e, without %.2e; worst relative error of x %.2e / %.2e\n",
                static_cast<unsigned long long>(d), with.relative_residual, without.relative_residual, worst_with,
                worst_without);
    EXPECT_LE(with.relative_residual, 1e-6) << "device " << d;
    EXPECT_LE(worst_with, 1e-4) << "device " << d;
    EXPECT_GE(worst_without, 1e-2) << "device " << d;
  }
}

TEST(CeresFit, AStartThatExplainsTheDataIsKeptWithoutASolve) {
  const FitModel m = stops_model();
  const std::vector<FitData> window{operation_of(1, 0.0)};
  std::vector<double> x = truth_of(m, 1, 0.0);
  x[0] *= 1.001;  // off by 0.1 % in θ1: explains the data to ~1e-3, not to rounding
  const double r = plugins::relative_residual(m, window, x, 1);
  ASSERT_GT(r, plugins::kExactResidual);
  plugins::FitLimits keep;
  keep.keep_residual = 1.1 * r;
  const FitResult kept = plugins::fit_current(m, FitSettings{}, window, x, 0.0, keep);
  EXPECT_TRUE(kept.ok);
  EXPECT_FALSE(kept.refitted);
  EXPECT_EQ(kept.iterations, 0);
  EXPECT_EQ(kept.x, x);
  keep.keep_residual = 0.5 * r;  // the same start against a tighter floor is refitted, and gets below it
  const FitResult refit = plugins::fit_current(m, FitSettings{}, window, x, 0.0, keep);
  EXPECT_TRUE(refit.refitted);
  EXPECT_LT(refit.relative_residual, 0.01 * r);
}

TEST(CeresFit, APassedDeadlineKeepsTheStartAndSaysSo) {
  const FitModel m = stops_model();
  const std::vector<FitData> window{operation_of(0, 0.0)};
  const std::vector<double> start(m.free.size(), 1.0);
  plugins::FitLimits limits;
  limits.deadline = plugins::FitLimits::Clock::now() - std::chrono::seconds(1);
  const FitResult r = plugins::fit_current(m, FitSettings{}, window, start, 0.0, limits);
  EXPECT_TRUE(r.ok);
  EXPECT_TRUE(r.timed_out);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ(r.x, start);
  EXPECT_TRUE(std::isfinite(r.relative_residual));
  EXPECT_NE(r.message.find("time limit"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace r2r
