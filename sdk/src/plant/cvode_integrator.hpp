// SUNDIALS CVODE (BDF, dense direct Newton, difference-quotient Jacobian) with its root finding for the events:
// the reference integrator. Re-initialised at every sample boundary (the input jumps) and after every event (the
// mode changes). Private to libr2r.
#pragma once

#include "hybrid_integrator.hpp"

namespace r2r {

class CvodeIntegrator final : public HybridIntegrator {
 public:
  CvodeIntegrator(const Rho& rho, const ContactOptions& contact, const Timeline& timeline, const PullIn& pull_in,
                  double rtol);
  ~CvodeIntegrator() override;
  struct Impl;  // SUNDIALS handles; public so the C callbacks can name it

 protected:
  int advance(Mode mode, double u, double t_end, bool armed_take_off, bool near_pending, double* t,
              detail::State* y) override;


 private:
  Impl* impl_;
};

}  // namespace r2r
