#include "subspace_basis.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "r2r/control/flat_controller.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r::plugins {

namespace {

constexpr double kResidualStep = 1e-4;  // central differences of the residual, in x

// ∂ŷ2/∂x_k at θ̂, analytic.
bool prediction_sensitivity(const FlatController& controller, const BasisPoint& at, const std::vector<int>& adapted,
                            Eigen::MatrixXd* D, std::string* why) {
  Eigen::MatrixXd S;
  if (const Feasibility f = controller.sensitivity(at.theta, &S); !f.ok()) {
    *why = "sensitivity infeasible: " + f.reason;
    return false;
  }
  D->resize(S.rows(), static_cast<Eigen::Index>(adapted.size()));
  for (std::size_t k = 0; k < adapted.size(); ++k)
    D->col(static_cast<Eigen::Index>(k)) = S.col(adapted[k] - 1) * at.scale(adapted[k]);
  return true;
}

// r(θ̂) = i − ŷ2 on the model device under u(θ̂).
bool residual_at(const FlatController& controller, SimulatedRelay& device, const Theta& theta, Profile* profile,
                 Eigen::VectorXd* r, std::string* why) {
  if (const Feasibility f = controller.compute(theta, profile); !f.ok()) {
    *why = "difference point infeasible: " + f.reason;
    return false;
  }
  Capture capture;
  if (const PlantFault fault = device.execute(profile->u, 1, &capture); !fault.ok) {
    *why = "model device: " + fault.reason;
    return false;
  }
  const std::vector<double>& i = device.trace().i;
  r->resize(static_cast<Eigen::Index>(i.size()));
  for (std::size_t k = 0; k < i.size(); ++k) (*r)(static_cast<Eigen::Index>(k)) = i[k] - profile->y2_hat[k];
  if (r->allFinite()) return true;
  *why = "non-finite residual";
  return false;
}

// ∂(i − ŷ2)/∂x_k at θ̂ on the model device rho_of(θ̂), central differences.
bool residual_sensitivity(const FlatController& controller, const BasisPoint& at, const std::vector<int>& adapted,
                          Eigen::MatrixXd* D, std::string* why) {
  const Rho rho = rho_of(at.theta, at.z_min, at.z_max);
  if (const std::string e = rho.validate(); !e.empty()) {
    *why = "θ̂ is not a device: " + e;
    return false;
  }
  PullIn no_pull_in;
  no_pull_in.max_duration = 0.0;  // outside the window: J does not see it
  SimulatedRelay device(rho, at.timeline, no_pull_in, SimOptions{});
  Profile profile;
  Eigen::VectorXd plus, minus;
  for (std::size_t k = 0; k < adapted.size(); ++k) {
    Theta th = at.theta;
    const int j = adapted[k];
    const double h = kResidualStep * at.scale(j);  // a step of kResidualStep in x_k = θ̂_j/scale_j
    th(j) = at.theta(j) + h;
    if (!residual_at(controller, device, th, &profile, &plus, why)) return false;
    th(j) = at.theta(j) - h;
    if (!residual_at(controller, device, th, &profile, &minus, why)) return false;
    if (k == 0) D->resize(plus.size(), static_cast<Eigen::Index>(adapted.size()));
    D->col(static_cast<Eigen::Index>(k)) = (plus - minus) / (2.0 * kResidualStep);
  }
  return true;
}

}  // namespace

Basis identity_basis(std::size_t n) {
  Basis b;
  b.n = b.r = n;
  b.V.assign(n * n, 0.0);
  for (std::size_t k = 0; k < n; ++k) b.V[k * n + k] = 1.0;
  return b;
}

Basis sensitivity_basis(const BasisPoint& at, const std::vector<int>& adapted, const BasisRule& rule) {
  const std::size_t n = adapted.size();
  const auto fallback = [&](std::string why) {
    Basis b = identity_basis(n);
    b.why = std::move(why);
    return b;
  };
  if (const std::string e = at.timeline.validate() + at.supply.validate(); !e.empty())
    return fallback("no usable geometry");
  const FlatController controller(at.timeline, at.supply);
  Eigen::MatrixXd D;
  std::string why;
  const bool ok = rule.sensitivity == BasisRule::Sensitivity::prediction
                      ? prediction_sensitivity(controller, at, adapted, &D, &why)
                      : residual_sensitivity(controller, at, adapted, &D, &why);
  if (!ok) return fallback(why);
  const Eigen::MatrixXd F = D.transpose() * D / at.timeline.f_s;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(F);
  if (eig.info() != Eigen::Success || !eig.eigenvalues().allFinite()) return fallback("eigen-decomposition failed");

  Basis b;
  b.n = n;
  const auto N = static_cast<Eigen::Index>(n);
  for (Eigen::Index c = N - 1; c >= 0; --c) b.eigenvalues.push_back(eig.eigenvalues()(c));  // ascending → largest first
  const double largest = b.eigenvalues.front();
  std::size_t r = 0;
  if (rule.kind == BasisRule::Kind::count) {
    r = std::min(rule.count, n);
  } else {
    while (r < n && b.eigenvalues[r] >= rule.threshold * largest) ++r;
  }
  r = std::max<std::size_t>(r, 1);
  b.r = r;
  for (std::size_t c = 0; c < r; ++c) {
    Eigen::VectorXd v = eig.eigenvectors().col(N - 1 - static_cast<Eigen::Index>(c));
    Eigen::Index at_max = 0;
    v.cwiseAbs().maxCoeff(&at_max);
    if (v(at_max) < 0) v = -v;
    for (std::size_t k = 0; k < n; ++k) b.V.push_back(v(static_cast<Eigen::Index>(k)));
  }
  return b;
}

}  // namespace r2r::plugins
