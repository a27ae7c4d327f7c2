// Fixed-step classical RK4 on the sample grid (u is constant within a step, so the step sees no input
// discontinuity) with event location by the Illinois method on the RK4 step length. Private to libr2r.
#pragma once

#include "hybrid_integrator.hpp"

namespace r2r {

class FastIntegrator final : public HybridIntegrator {
 public:
  FastIntegrator(const Rho& rho, const ContactOptions& contact, const Timeline& timeline, const PullIn& pull_in,
                 int substeps);

 protected:
  int advance(Mode mode, double u, double t_end, bool armed_take_off, bool near_pending, double* t,
              detail::State* y) override;

 private:
  // One RK4 step of length h; false when a stage leaves the admissible set (flux at saturation, non-finite).
  bool rk4(Mode mode, const detail::State& y, double u, double h, detail::State* out) const;
  // The same step in a held mode (z, v fixed): bit-identical, only the flux is integrated.
  bool rk4_held(Mode mode, const detail::State& y, double u, double h, detail::State* out) const;
  // The crossing of event e in (lo, hi] of the step from y, with g(lo) > 0 ≥ g(hi); returns the step length at
  // or just past the crossing.
  double locate(Mode mode, const detail::State& y, double u, int e, bool armed, bool near, double lo, double g_lo,
                double hi, double g_hi) const;

  double h_;  // nominal step, s
};

}  // namespace r2r
