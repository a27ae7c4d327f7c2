// The feedforward voltage profile and the predicted current of one operation for one θ̂ (§3, §5).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "r2r/control/flat_inversion.hpp"

namespace r2r {

// The samples of one operation. Sized once (Profile::resize), then filled without allocation.
struct Profile {
  std::vector<double> u;            // voltage held over [t_k, t_k+1), clipped to the supply, V
  std::vector<double> u_ff;         // unclipped u_ff(t_k + 1/(2 f_s)), V
  std::vector<double> y1_hat;       // predicted x1 at t_k, H⁻¹
  std::vector<double> y2_hat;       // predicted (unclipped) coil current at t_k, A (î with the extended model)
  std::vector<double> x3_ref;       // flux linkage x3 at t_k, Wb: the reference of flux actuation
  int clipped = 0;                  // samples where u ≠ u_ff
  void resize(int n);
  int size() const { return static_cast<int>(u.size()); }
};

class FlatController {
 public:
  FlatController(const Timeline& timeline, const SupplyLimits& supply);

  // Fills `out` (resized if needed). On an infeasible θ̂ returns where and why, and `out` is unspecified. Every
  // sample has the bits of FlatInversion::at at t_k and at t_k + 1/(2 f_s): the samples of a phase are evaluated
  // a vector of them at a time by at()'s operations in at()'s order (no contraction, no reassociation), and an
  // infeasible θ̂ is evaluated again instant by instant (compute_by_instants) for the first failing instant.
  Feasibility compute(const Theta& theta_hat, Profile* out) const;
  // compute() with a given vector width: 2 doubles (SSE2) or 4 (AVX2, only where RelayBatch::available says so).
  // compute() takes the width of RelayBatch::simd() (R2R_SIMD); every width gives the same bits.
  Feasibility compute(const Theta& theta_hat, Profile* out, int vector_width) const;

  // ∂ŷ2,k/∂θ̂_j at t_k, analytic, column j−1 for j = 1..10 (θ7 does not enter ŷ2; its column is zero; column 10
  // is ∂î/∂θ10 = ẋ3, the eddy loop's).
  Feasibility sensitivity(const Theta& theta_hat, Eigen::MatrixXd* dy2_dtheta) const;

  const Timeline& timeline() const { return inv_.timeline(); }
  const SupplyLimits& supply() const { return supply_; }

 private:
  // compute() one instant at a time: FlatInversion::at (with the held phases' balance computed once per phase),
  // stopping at the first infeasible instant with its reason.
  Feasibility compute_by_instants(const Theta& theta_hat, Profile* out) const;

  FlatInversion inv_;
  SupplyLimits supply_;
  // The θ-independent part of the inversion at t_k and at t_k + 1/(2 f_s), computed once.
  std::vector<FlatInversion::Shape> at_sample_, at_mid_;
  // The same shapes a field per array (what the vector evaluation loads), and where the phases change: the
  // instants [0, motion) are pre-flux, [motion, hold) motion, [hold, n) hold (shape() is monotone in t).
  struct ShapeColumns {
    std::vector<double> s0, s1, s2, s3, a, a_dot;
    int motion = 0, hold = 0;
  };
  ShapeColumns sample_columns_, mid_columns_;
};

}  // namespace r2r
