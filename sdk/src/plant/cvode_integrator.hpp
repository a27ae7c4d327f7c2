// SUNDIALS CVODE (BDF, dense direct Newton, difference-quotient Jacobian) with its root finding for the events:
// the reference integrator. Re-initialised at every sample boundary (the input jumps) and after every event (the
// mode changes). With the energy ledger the state carries four more components, the integrals of §11.1's energy
// flows (input, copper, eddy, mechanical work), under the same error control. Private to libr2r.
#pragma once

#include "hybrid_integrator.hpp"

namespace r2r {

class CvodeIntegrator final : public HybridIntegrator {
 public:
  CvodeIntegrator(const Rho& rho, const ContactOptions& contact, const DynamicsOptions& dynamics,
                  const Timeline& timeline, double rtol, bool energy_ledger);
  ~CvodeIntegrator() override;
  struct Impl;  // SUNDIALS handles; public so the C callbacks can name it

 protected:
  int advance(Mode mode, const AppliedVoltage& u, double t_end, bool armed_take_off, bool near_pending, double* t,
              detail::State* y) override;
  void on_start() override;
  void on_finish(SimTrace* trace) override;


 private:
  Impl* impl_;
};

}  // namespace r2r
