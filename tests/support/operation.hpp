// One simulated operation for the tests: profile for θ̂, play it on a device, metrics.
#pragma once

#include <gtest/gtest.h>

#include "r2r/control/flat_controller.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r::testing {

struct OperationResult {
  Profile profile;
  Capture capture;
  SimTrace trace;
  OperationMetrics metrics;
};

inline OperationResult operate(const Rho& rho, const Theta& theta_hat, SimOptions so = {}, Timeline tl = {},
                               SupplyLimits supply = {}, PullIn pull_in = {}) {
  OperationResult r;
  FlatController fc(tl, supply);
  const Feasibility f = fc.compute(theta_hat, &r.profile);
  EXPECT_TRUE(f.ok()) << f.reason;
  SimulatedRelay plant(rho, tl, pull_in, so);
  const PlantFault fault = plant.execute(r.profile.u, 1, &r.capture);
  EXPECT_TRUE(fault.ok) << fault.reason;
  r.trace = plant.trace();
  r.metrics = compute_metrics(tl, rho, so.contact, r.profile, r.capture, r.trace);
  return r;
}

inline OperationResult play(const Rho& rho, const std::vector<double>& u, SimOptions so = {}, Timeline tl = {},
                            PullIn pull_in = {}) {
  OperationResult r;
  r.profile.resize(tl.samples());
  r.profile.u = u;
  SimulatedRelay plant(rho, tl, pull_in, so);
  const PlantFault fault = plant.execute(u, 1, &r.capture);
  EXPECT_TRUE(fault.ok) << fault.reason;
  r.trace = plant.trace();
  r.metrics = compute_metrics(tl, rho, so.contact, r.profile, r.capture, r.trace);
  return r;
}

// θ of the device itself, with the stroke mapping: `paper` keeps the nominal stops θ8, θ9.
inline Theta true_theta(const Rho& rho, Mapping mapping) {
  Theta th = theta_of(rho);
  if (mapping == Mapping::paper) {
    const Theta nom = theta_of(Rho::nominal());
    th(8) = nom(8), th(9) = nom(9);
  }
  return th;
}

inline SimOptions with_integrator(Integrator i) {
  SimOptions so;
  so.integrator = i;
  return so;
}

}  // namespace r2r::testing
