#include "hybrid_integrator.hpp"

#include <cassert>
#include <cstdio>
#include <cstdlib>

namespace r2r {

HybridIntegrator::HybridIntegrator(const Rho& rho, const ContactOptions& contact, const DynamicsOptions& dynamics,
                                   const Timeline& timeline)
    : dyn_(rho, contact, dynamics), timeline_(timeline) {}

void HybridIntegrator::start(SimTrace* trace, std::size_t samples) {
  trace->start(samples);
  mode_ = Mode::held_open;
  y_ = {dyn_.p.z_max, 0.0, 0.0};
  t_ = 0.0;
  armed_take_off_ = false;
  near_pending_ = true;
  on_start();
}

void HybridIntegrator::finish(double t_f, SimTrace* trace) {
  trace->pull_in_duration = t_ - t_f;
  trace->closed_at_end = mode_ == Mode::held_closed;
  trace->final_mode = mode_;
  trace->t_end = t_;
  on_finish(trace);
}

void HybridIntegrator::integrate_interval(double t_end, const AppliedVoltage& u, bool stop_when_closed,
                                          SimTrace* trace) {
  // Each event changes the mode or disarms its own function, so a finite number of events per interval is the
  // normal case; the bound only turns a modelling bug (Zeno chattering) into a loud stop.
  constexpr int kMaxEventsPerInterval = 10000;
  for (int events = 0; t_ < t_end; ++events) {
    if (events > kMaxEventsPerInterval) {
      std::fprintf(stderr, "r2r: hybrid relay: more than %d events in one sample interval at t = %.9g s\n",
                   kMaxEventsPerInterval, t_);
      std::abort();
    }
    const int ev = advance(mode_, u, t_end, armed_take_off_, near_pending_, &t_, &y_);
    if (ev < 0) {
      t_ = t_end;
      // A free armature found beyond a stop without a located crossing left the stop and returned within
      // numerical noise (grazing): it arrives now.
      if (mode_ == Mode::free && y_[0] < dyn_.p.z_min) arrive_closed(trace);
      if (mode_ == Mode::free && y_[0] > dyn_.p.z_max) arrive_open();
      break;
    }
    handle(ev, trace);
    ++trace->events;
    if (stop_when_closed && mode_ == Mode::held_closed) return;
  }
}

void HybridIntegrator::handle(int event, SimTrace* trace) {
  switch (event) {
    case detail::kImpactClosed: arrive_closed(trace); break;
    case detail::kImpactOpen: arrive_open(); break;
    case detail::kTakeOff:
      trace->take_offs.push_back(t_);
      armed_take_off_ = false;
      break;
    case detail::kNear:
      trace->t_near = t_;
      near_pending_ = false;
      break;
    case detail::kLeaveStop:
      mode_ = Mode::free;
      y_[1] = 0.0;
      break;
    default: assert(false && "unknown event");
  }
}

// Arrival at z_min in free motion: an impact (§2). Rebound e|v|; slower than the sticking speed it sticks, and
// it is held only while the net force presses it into the stop.
void HybridIntegrator::arrive_closed(SimTrace* trace) {
  const double speed = y_[1] < 0.0 ? -y_[1] : 0.0;
  trace->impacts.push_back({t_, speed});
  armed_take_off_ = true;
  y_[0] = dyn_.p.z_min;
  const double rebound = dyn_.contact.restitution * speed;
  if (rebound < dyn_.contact.sticking_speed) {
    y_[1] = 0.0;
    mode_ = dyn_.net_force(dyn_.p.z_min, 0.0, y_[2]) <= 0.0 ? Mode::held_closed : Mode::free;
  } else {
    y_[1] = rebound;
    mode_ = Mode::free;
  }
}

void HybridIntegrator::arrive_open() {
  const double speed = y_[1] > 0.0 ? y_[1] : 0.0;
  y_[0] = dyn_.p.z_max;
  const double rebound = dyn_.contact.restitution * speed;
  if (rebound < dyn_.contact.sticking_speed) {
    y_[1] = 0.0;
    mode_ = dyn_.net_force(dyn_.p.z_max, 0.0, y_[2]) >= 0.0 ? Mode::held_open : Mode::free;
  } else {
    y_[1] = -rebound;
    mode_ = Mode::free;
  }
}

}  // namespace r2r
