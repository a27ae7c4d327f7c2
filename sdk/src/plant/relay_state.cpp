#include "r2r/plant/relay_state.hpp"

namespace r2r {

const char* to_string(Mode m) {
  switch (m) {
    case Mode::held_open: return "held open";
    case Mode::free: return "free";
    case Mode::held_closed: return "held closed";
  }
  return "?";
}

void SimTrace::start(std::size_t samples) {
  for (std::vector<double>* x : {&z, &v, &lambda, &i, &u}) x->resize(samples);
  impacts.clear();
  take_offs.clear();
  t_near = kNaN;
  closed_in_window = closed_at_end = false;
  pull_in_duration = t_end = 0.0;
  final_mode = Mode::held_open;
  events = 0;
  energy = EnergyLedger{};
}

void SimTrace::clear() {
  z.clear();
  v.clear();
  lambda.clear();
  i.clear();
  u.clear();
  lambda_hat.clear();
  impacts.clear();
  take_offs.clear();
  t_near = kNaN;
  closed_in_window = closed_at_end = false;
  pull_in_duration = t_end = 0.0;
  final_mode = Mode::held_open;
  events = 0;
  energy = EnergyLedger{};
}

}  // namespace r2r
