// The identifiable model of §3 with its stops at x1 = θ8 (open) and θ9 (closed), integrated for the tests only:
// RK4 with 0.05 µs steps, stops by projection (the events it meets are gentle, so O(h) event timing is enough).
// It shares no code with the library.
#pragma once

#include <cmath>
#include <vector>

#include "r2r/control/timeline.hpp"
#include "r2r/model/theta.hpp"

namespace r2r::testing {

struct X {
  double x1, x2, x3;
};

// ẋ1 = x2, ẋ2 = −θ1 x1 − θ2 x2 − ½ θ4 x3² − θ3, ẋ3 = −θ7 x3 (x1 + θ5/(1 − |x3|/θ6)) + u.
// Extended model (§11, θ10 = 1/R_e): u = ẋ3 + θ7 (i_m + θ10 ẋ3), so ẋ3 = (u − θ7 i_m)/(1 + θ7 θ10), and the coil
// current is i_m + θ10 ẋ3 (with θ10 = 0 the plain model, by the same operations).
inline X rhs(const Theta& th, const X& s, double u, bool held) {
  const double y2 = s.x3 * (s.x1 + th(5) / (1.0 - std::abs(s.x3) / th(6)));
  const double acc = -th(1) * s.x1 - th(2) * s.x2 - 0.5 * th(4) * s.x3 * s.x3 - th(3);
  return {held ? 0.0 : s.x2, held ? 0.0 : acc, (-th(7) * y2 + u) / (1.0 + th(7) * th(10))};
}

// The coil current of the (extended) model in state s under input u.
inline double coil_current(const Theta& th, const X& s, double u) {
  const double i_m = s.x3 * (s.x1 + th(5) / (1.0 - std::abs(s.x3) / th(6)));
  return i_m + th(10) * rhs(th, s, u, true).x3;
}

inline double accel(const Theta& th, const X& s) { return -th(1) * s.x1 - th(2) * s.x2 - 0.5 * th(4) * s.x3 * s.x3 - th(3); }

// Integrates with the input u(t) given as a function; records x1 and y2 at the sample instants.
template <class U>
void integrate_identifiable(const Theta& th, const Timeline& tl, U u_of_t, std::vector<double>* x1, std::vector<double>* y2) {
  const int per_sample = 200;  // 0.05 µs steps
  const double h = tl.dt() / per_sample;
  X s{th(8), 0.0, 0.0};
  bool held = true;  // held open at x1 = θ8 while the net force presses into the stop (x1 increasing)
  for (int k = 0; k < tl.samples(); ++k) {
    (*x1)[static_cast<std::size_t>(k)] = s.x1;
    (*y2)[static_cast<std::size_t>(k)] = coil_current(th, s, u_of_t(tl.t(k)));
    for (int j = 0; j < per_sample; ++j) {
      const double t = tl.t(k) + j * h;
      const bool h_held = held;
      auto add = [](const X& a, const X& d, double c) { return X{a.x1 + c * d.x1, a.x2 + c * d.x2, a.x3 + c * d.x3}; };
      const X k1 = rhs(th, s, u_of_t(t), h_held);
      const X k2 = rhs(th, add(s, k1, h / 2), u_of_t(t + h / 2), h_held);
      const X k3 = rhs(th, add(s, k2, h / 2), u_of_t(t + h / 2), h_held);
      const X k4 = rhs(th, add(s, k3, h), u_of_t(t + h), h_held);
      s = {s.x1 + h / 6 * (k1.x1 + 2 * k2.x1 + 2 * k3.x1 + k4.x1), s.x2 + h / 6 * (k1.x2 + 2 * k2.x2 + 2 * k3.x2 + k4.x2),
           s.x3 + h / 6 * (k1.x3 + 2 * k2.x3 + 2 * k3.x3 + k4.x3)};
      // Stops: x1 ∈ [θ9, θ8]; held while the net force presses into the stop.
      if (h_held) {
        const bool at_open = s.x1 >= th(8);
        if ((at_open && accel(th, s) < 0.0) || (!at_open && accel(th, s) > 0.0)) held = false;
      } else if (s.x1 <= th(9)) {
        s.x1 = th(9), s.x2 = 0.0, held = accel(th, s) <= 0.0;
      } else if (s.x1 > th(8)) {
        s.x1 = th(8), s.x2 = 0.0, held = true;
      }
    }
  }
}

}  // namespace r2r::testing
