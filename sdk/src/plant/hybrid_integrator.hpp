// One simulated operation of the hybrid relay: the automaton of §2 (modes, impacts, sticking, take-off beyond the
// contact resolution, t_near) and the pull-in guarantee of §5, over a continuous-time integrator supplied by a
// subclass. Private to libr2r.
#pragma once

#include <span>

#include "r2r/control/timeline.hpp"
#include "r2r/plant/relay_state.hpp"
#include "relay_dynamics.hpp"

namespace r2r {

class HybridIntegrator {
 public:
  HybridIntegrator(const Rho& rho, const ContactOptions& contact, const Timeline& timeline, const PullIn& pull_in);
  HybridIntegrator(const HybridIntegrator&) = delete;
  HybridIntegrator& operator=(const HybridIntegrator&) = delete;
  virtual ~HybridIntegrator() = default;

  // From rest (held open, λ = 0) under u held over [t_k, t_k+1), then the pull-in guarantee; fills `trace`.
  void run(std::span<const double> u, SimTrace* trace);

 protected:
  // Integrates `mode` with constant u from *t toward t_end. Stops at t_end (returns −1) or at the first falling
  // zero of an event function of RelayDynamics::events (returns the event; *t, *y at the crossing, on or just
  // past it). Must not return an event whose function was already ≤ 0 at the start.
  virtual int advance(Mode mode, double u, double t_end, bool armed_take_off, bool near_pending, double* t,
                      detail::State* y) = 0;

  detail::RelayDynamics dyn_;
  Timeline timeline_;

 private:
  void integrate_interval(double t_end, double u, bool stop_when_closed, SimTrace* trace);
  void handle(int event, SimTrace* trace);
  void arrive_closed(SimTrace* trace);
  void arrive_open();

  PullIn pull_in_;
  // Automaton state.
  Mode mode_ = Mode::held_open;
  detail::State y_{};
  double t_ = 0.0;
  bool armed_take_off_ = false;  // in or after a contact at z_min, not yet departed beyond the resolution
  bool near_pending_ = true;
};

}  // namespace r2r
