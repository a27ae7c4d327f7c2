// The Jacobian of the model's current with respect to the fitted x, in one integration (the `ceres` fit's
// derivatives, `jacobian: tangent`).
//
// Central differences cost 2p + 1 simulations of the model per Jacobian (19 with θ10). Here the same hybrid
// model (the plant of §2 with the eddy loop ε = θ10 R, docs/model.md) is integrated once in forward-mode dual
// numbers (ceres::Jet): every state carries its derivative with respect to the p components of x, so each RK4
// step of the model on the sample grid is also its tangent-linear step, and the sampled current comes out with
// its row of the Jacobian. The hybrid automaton is the simulator's: held open, free flight, held closed, with
// the events located on the values (regula falsi on the step length). With the model's contact (restitution 0:
// every arrival sticks or leaves at rest) a reset sets z and v to a stop and to 0, constants whose derivatives
// are 0, and λ is continuous with its derivative (λ̇ is the same on both sides of an arrival: the gap is the
// stop's either way), so the event times need no correction at first order.
//
// The values of this integration are the simulator's up to its step splitting (velocity reversals, t_near and
// take-off crossings split an RK4 step in SimulatedRelay, not here): the residual of the fit stays the
// simulator's own (model_current), only its derivatives come from here.
#pragma once

#include <vector>

#include "current_fit.hpp"

namespace r2r::plugins {

// ∂i_k/∂x_j of the model at x under data.u, data.R for the first `samples` samples (i as model.sensor reads it),
// row-major into `jacobian` (samples × model.free.size()); the current itself (the dual numbers' values, read
// by the sensor too) into *current when not null.
// False if x is not a device, the model leaves its domain (flux at saturation, non-finite) or `samples` exceeds
// the data.
bool model_jacobian(const FitModel& model, const std::vector<double>& x, const FitData& data, int samples,
                    int substeps, double* jacobian, std::vector<double>* current = nullptr);

}  // namespace r2r::plugins
