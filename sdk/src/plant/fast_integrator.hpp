// Fixed-step classical RK4 on the sample grid (u is constant within a step, so the step sees no input
// discontinuity) with event location by the Illinois method on the RK4 step length. Private to libr2r.
#pragma once

#include "hybrid_integrator.hpp"

namespace r2r {

class FastIntegrator final : public HybridIntegrator {
 public:
  FastIntegrator(const Rho& rho, const ContactOptions& contact, const DynamicsOptions& dynamics,
                 const Timeline& timeline, int substeps);

  double step() const { return h_; }  // nominal RK4 step, s

 protected:
  int advance(Mode mode, const AppliedVoltage& u, double t_end, bool armed_take_off, bool near_pending, double* t,
              detail::State* y) override;

 private:
  // advance() for the plant of §2 (kPlain: ε = κ = 0 and a constant voltage) or the general one.
  template <bool kPlain>
  int advance_with(Mode mode, const AppliedVoltage& u, double t_end, bool armed_take_off, bool near_pending,
                   double* t, detail::State* y);
  // One RK4 step of length h from (t, y); false when a stage leaves the admissible set (flux at saturation,
  // non-finite). The voltage is evaluated at the stage times t, t + h/2, t + h (a constant without a lag).
  template <bool kPlain>
  bool rk4(Mode mode, const detail::State& y, double t, const AppliedVoltage& u, double h, detail::State* out) const;
  // The same step in a held mode (z, v fixed): bit-identical, only the flux is integrated.
  template <bool kPlain>
  bool rk4_held(Mode mode, const detail::State& y, double t, const AppliedVoltage& u, double h,
                detail::State* out) const;
  // The crossing of event e in (lo, hi] of the step from (t, y), with g(lo) > 0 ≥ g(hi); returns the step length
  // at or just past the crossing.
  template <bool kPlain>
  double locate(Mode mode, const detail::State& y, double t, const AppliedVoltage& u, int e, bool armed, bool near,
                double lo, double g_lo, double hi, double g_hi) const;

  double h_;  // nominal step, s
};

}  // namespace r2r
