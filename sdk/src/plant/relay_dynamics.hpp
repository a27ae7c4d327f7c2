// The continuous physics of the relay (§2) in one mode, and the event functions of its hybrid automaton.
// Private to libr2r: shared by both integrators so that they differ only in how they integrate.
#pragma once

#include <array>
#include <cmath>

#include "r2r/model/rho.hpp"
#include "r2r/plant/magnetic_circuit.hpp"
#include "r2r/plant/relay_state.hpp"

namespace r2r::detail {

// State y = (z, v, λ): gap m, velocity m/s, flux linkage Wb.
using State = std::array<double, 3>;

// Event functions, each with the direction of the crossing that counts.
enum Event : int {
  kImpactClosed = 0,  // free: g = z − z_min falls through 0 (arrival at the closed stop)
  kImpactOpen,        // free: g = z_max − z falls through 0 (arrival at the open stop)
  kTakeOff,           // free: g = z − z_min − resolution rises through 0 (departure beyond resolution)
  kNear,              // free: g = z − z_min − near_gap falls through 0 (t_near)
  kLeaveStop,         // held: net force turns away from the stop
  kEventCount
};

struct RelayDynamics {
  RelayDynamics(const Rho& rho, const ContactOptions& c, const DynamicsOptions& d = {})
      : p(rho), contact(c), options(d), circuit(rho, d), inv_m(1.0 / rho.m) {}

  Rho p;
  ContactOptions contact;
  DynamicsOptions options;
  MagneticCircuit circuit;  // current law and force, with the eddy loop and the gap law of §11
  double inv_m;             // reciprocal: the right-hand side runs millions of times per Monte Carlo

  // kPlain: the plant of §2 (ε = κ = 0, asserted by `plain`), written without the options' branches; both
  // instantiations give the same numbers when ε = κ = 0.
  bool plain() const { return !options.active(); }

  // The magnetizing current i_m = λ (R_g(z) + R_c0 / (1 − |λ|/λ_sat)), A (the coil current without eddy loop).
  template <bool kPlain = false>
  double current(double z, double lambda) const {
    if constexpr (kPlain) return circuit.plain_current(z, lambda);
    return circuit.magnetizing_current(z, lambda);
  }
  // Net force toward larger z (open): −k_s (z − z_s) − c v − ½ λ² ∂R_g/∂z, N.
  template <bool kPlain = false>
  double net_force(double z, double v, double lambda) const {
    if constexpr (kPlain) return -p.k_s * (z - p.z_s) - p.c * v - circuit.plain_force(lambda);
    return -p.k_s * (z - p.z_s) - p.c * v - circuit.magnetic_force(z, lambda);
  }
  // λ̇, Wb/s.
  template <bool kPlain = false>
  double flux_rate(double z, double lambda, double u) const {
    if constexpr (kPlain) return u - p.R * circuit.plain_current(z, lambda);
    return circuit.flux_rate(z, lambda, u);
  }
  // The gap of a mode: the stop's when held.
  double gap(Mode mode, double z) const {
    return mode == Mode::free ? z : (mode == Mode::held_closed ? p.z_min : p.z_max);
  }
  // The flux must stay below saturation for the current law to hold; an integrator that leaves it must refine.
  // (NaN fails the comparison, so this also rejects non-finite states.)
  bool admissible(const State& y) const {
    return std::fabs(y[2]) < p.lambda_sat && std::fabs(y[0]) < 1e3 && std::fabs(y[1]) < 1e6;
  }

  template <bool kPlain = false>
  void rhs(Mode mode, const State& y, double u, State* dy) const {
    const double z = mode == Mode::free ? y[0] : (mode == Mode::held_closed ? p.z_min : p.z_max);
    (*dy)[2] = flux_rate<kPlain>(z, y[2], u);
    if (mode == Mode::free) {
      (*dy)[0] = y[1];
      (*dy)[1] = net_force<kPlain>(y[0], y[1], y[2]) * inv_m;
    } else {
      (*dy)[0] = 0.0;
      (*dy)[1] = 0.0;
    }
  }

  // Event function values in `mode`; inactive events get +1 (never cross). `armed_take_off`: a contact
  // happened and the armature has not yet departed beyond the resolution; `near_pending`: t_near not yet seen.
  template <bool kPlain = false>
  void events(Mode mode, const State& y, bool armed_take_off, bool near_pending, std::array<double, kEventCount>* g) const {
    g->fill(1.0);
    if (mode == Mode::free) {
      (*g)[kImpactClosed] = y[0] - p.z_min;
      (*g)[kImpactOpen] = p.z_max - y[0];
      if (armed_take_off) (*g)[kTakeOff] = -(y[0] - p.z_min - contact.resolution);  // falls when z rises
      if (near_pending) (*g)[kNear] = y[0] - p.z_min - contact.near_gap;
    } else if (mode == Mode::held_closed) {
      (*g)[kLeaveStop] = -net_force<kPlain>(p.z_min, 0.0, y[2]);  // > 0 while pressed into the closed stop
    } else {
      (*g)[kLeaveStop] = net_force<kPlain>(p.z_max, 0.0, y[2]);   // > 0 while pressed into the open stop
    }
  }
};

}  // namespace r2r::detail
