#include "hybrid_integrator.hpp"

#include <cassert>
#include <cstdio>
#include <cstdlib>

namespace r2r {

HybridIntegrator::HybridIntegrator(const Rho& rho, const ContactOptions& contact, const Timeline& timeline,
                                   const PullIn& pull_in)
    : dyn_(rho, contact), timeline_(timeline), pull_in_(pull_in) {}

void HybridIntegrator::run(std::span<const double> u, SimTrace* trace) {
  const Rho& p = dyn_.p;
  const int n = static_cast<int>(u.size());
  trace->clear();
  trace->z.resize(static_cast<std::size_t>(n));
  trace->v.resize(static_cast<std::size_t>(n));
  trace->lambda.resize(static_cast<std::size_t>(n));
  trace->i.resize(static_cast<std::size_t>(n));

  mode_ = Mode::held_open;
  y_ = {p.z_max, 0.0, 0.0};
  t_ = 0.0;
  armed_take_off_ = false;
  near_pending_ = true;

  for (int k = 0; k < n; ++k) {
    const auto s = static_cast<std::size_t>(k);
    trace->z[s] = y_[0];
    trace->v[s] = y_[1];
    trace->lambda[s] = y_[2];
    trace->i[s] = dyn_.current(y_[0], y_[2]);
    integrate_interval(timeline_.t(k + 1), u[s], false, trace);
  }
  trace->closed_in_window = mode_ == Mode::held_closed;

  // Pull-in guarantee (§5): the rated voltage until held closed, for at most max_duration.
  const double t_f = t_;
  if (mode_ != Mode::held_closed) {
    for (int k = n; mode_ != Mode::held_closed; ++k) {
      const double t_next = timeline_.t(k + 1);
      if (t_next - t_f > pull_in_.max_duration * (1.0 + 1e-12)) break;
      integrate_interval(t_next, pull_in_.rated_voltage, true, trace);
    }
  }
  trace->pull_in_duration = t_ - t_f;
  trace->closed_at_end = mode_ == Mode::held_closed;
  trace->final_mode = mode_;
  trace->t_end = t_;
}

void HybridIntegrator::integrate_interval(double t_end, double u, bool stop_when_closed, SimTrace* trace) {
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
