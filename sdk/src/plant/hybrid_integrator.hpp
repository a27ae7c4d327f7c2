// The hybrid relay: the automaton of §2 (modes, impacts, sticking, take-off beyond the contact resolution, t_near)
// over a continuous-time integrator supplied by a subclass. SimulatedRelay drives it one sample interval at a
// time (driver → dynamics → sensor, and the pull-in guarantee of §5). Private to libr2r.
#pragma once

#include <span>

#include "r2r/control/timeline.hpp"
#include "r2r/plant/driver.hpp"
#include "r2r/plant/relay_state.hpp"
#include "relay_dynamics.hpp"

namespace r2r {

class HybridIntegrator {
 public:
  HybridIntegrator(const Rho& rho, const ContactOptions& contact, const DynamicsOptions& dynamics,
                   const Timeline& timeline);
  HybridIntegrator(const HybridIntegrator&) = delete;
  HybridIntegrator& operator=(const HybridIntegrator&) = delete;
  virtual ~HybridIntegrator() = default;

  // The device of the next operation (drift, §11.3): same options, another ρ.
  virtual void set_rho(const Rho& rho) { dyn_ = detail::RelayDynamics(rho, dyn_.contact, dyn_.options); }

  // At rest: held open, λ = 0, t = 0; starts `trace` for `samples` window samples (SimTrace::start).
  void start(SimTrace* trace, std::size_t samples);
  // Integrates under the applied voltage `u` from t to t_end, handling every event; with `stop_when_closed` it
  // returns as soon as the armature is held closed.
  void integrate_interval(double t_end, const AppliedVoltage& u, bool stop_when_closed, SimTrace* trace);
  // Fills the end-of-operation fields of `trace` (mode, closed flags, t_end, pull-in duration since t_f).
  void finish(double t_f, SimTrace* trace);

  const detail::State& state() const { return y_; }
  Mode mode() const { return mode_; }
  double t() const { return t_; }
  bool armed_take_off() const { return armed_take_off_; }
  bool near_pending() const { return near_pending_; }
  // What integrate_interval(t_end, ...) leaves when its interval is one step to `y` that meets no event (the
  // lock-step of RelayBatch computed that step): the state and t = t_end, mode and flags unchanged.
  void end_interval_at(const detail::State& y, double t_end) { y_ = y, t_ = t_end; }
  const detail::RelayDynamics& dynamics() const { return dyn_; }

 protected:
  // Integrates `mode` under u(t) from *t toward t_end. Stops at t_end (returns −1) or at the first falling zero
  // of an event function of RelayDynamics::events (returns the event; *t, *y at the crossing, on or just past
  // it). Must not return an event whose function was already ≤ 0 at the start.
  virtual int advance(Mode mode, const AppliedVoltage& u, double t_end, bool armed_take_off, bool near_pending,
                      double* t, detail::State* y) = 0;
  // Called by start(): a subclass resets what it accumulates over an operation (the energy ledger).
  virtual void on_start() {}
  // Called by finish(): a subclass adds what it accumulated to the trace.
  virtual void on_finish(SimTrace*) {}

  detail::RelayDynamics dyn_;
  Timeline timeline_;

 private:
  void handle(int event, SimTrace* trace);
  void arrive_closed(SimTrace* trace);
  void arrive_open();

  // Automaton state.
  Mode mode_ = Mode::held_open;
  detail::State y_{};
  double t_ = 0.0;
  bool armed_take_off_ = false;  // in or after a contact at z_min, not yet departed beyond the resolution
  bool near_pending_ = true;
};

}  // namespace r2r
