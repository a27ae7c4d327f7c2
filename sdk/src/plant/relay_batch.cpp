#include "r2r/plant/relay_batch.hpp"

#include <algorithm>
#include <cmath>

#include "fast_integrator.hpp"
#include "r2r/model/noise.hpp"

namespace r2r {

namespace {

constexpr int L = RelayBatch::kLanes;
// GCC's vector extensions (also Clang's): each operation is the elementwise IEEE operation of the scalar code,
// comparisons give lane masks (all ones or zero) and `m ? a : b` selects per lane, both sides computed. A vector
// is two doubles, the 128-bit SSE2 register of the x86-64 baseline; the L lanes are G vectors, and each stage runs
// over all G before the next, so that the core overlaps G independent dependency chains.
constexpr int W = 2;
constexpr int G = L / W;
static_assert(L % W == 0, "the lanes fill whole vectors");
using V = double __attribute__((vector_size(W * sizeof(double))));
using M = decltype(V{} < V{});

struct Lanes {
  V g[G];
  double operator[](int l) const { return g[l / W][l % W]; }
  void set(int l, double x) { g[l / W][l % W] = x; }
};
struct Masks {
  M g[G];
  bool operator[](int l) const { return g[l / W][l % W] != 0; }
  void set(int l, bool x) { g[l / W][l % W] = x ? -1 : 0; }
};

inline V vabs(V x) { return reinterpret_cast<V>(reinterpret_cast<M>(x) & 0x7fffffffffffffffL); }  // std::fabs

// Each lane's constants of RelayDynamics (the plain current law and force of MagneticCircuit).
struct Params {
  Lanes R_g0, k_g, R_c0, inv_lambda_sat, lambda_sat, R, k_s, z_s, c, inv_m, z_min, z_max, resolution, near_gap;
};

// Each lane's automaton state at the start of an interval.
struct States {
  Lanes z, v, lambda, h, u;
  Lanes stop;          // z of the held mode's stop
  Masks free, closed;  // Mode::free, Mode::held_closed (neither: held open)
  Masks armed, near;   // HybridIntegrator::armed_take_off(), near_pending()
};

// One step of every lane, and whether FastIntegrator::advance would take it as it is.
struct Step {
  Lanes z, v, lambda;
  Masks plain;
};

// RelayDynamics::rhs<true> of group g's lanes at (z, v, λ), each in its own mode: a held lane's current sees the
// stop's z and it gets ż = v̇ = 0. The scalar code's operations in its order; the mode selects.
inline void rhs(const Params& p, const States& y, int g, V z, V v, V lambda, V* dz, V* dv, V* dl) {
  const M free = y.free.g[g];
  const V zc = free ? z : y.stop.g[g];
  const V i = lambda * (p.R_g0.g[g] + p.k_g.g[g] * zc + p.R_c0.g[g] / (1.0 - vabs(lambda) * p.inv_lambda_sat.g[g]));
  const V force = -p.k_s.g[g] * (z - p.z_s.g[g]) - p.c.g[g] * v - 0.5 * p.k_g.g[g] * lambda * lambda;
  *dl = y.u.g[g] - p.R.g[g] * i;
  *dz = free ? v : V{};
  *dv = free ? force * p.inv_m.g[g] : V{};
}

// RelayDynamics::admissible.
inline M admissible(const Params& p, int g, V z, V v, V lambda) {
  return (vabs(lambda) < p.lambda_sat.g[g]) & (vabs(z) < 1e3) & (vabs(v) < 1e6);
}

// FastIntegrator::rk4<true> (free lanes) and rk4_held<true> (held lanes) of step h for every lane, and whether
// advance_with<true> would take that step as it is: every stage admissible (no halving), a free lane's velocity
// keeps its sign (no turning point), and no event function of RelayDynamics::events at or below zero at the end.
// rk4_held is the general step with ż = v̇ = 0 operation for operation (its z, v are base + c·0, checked once),
// so one formula serves both.
void rk4(const Params& p, const States& y, Step* s) {
  V k1z[G], k1v[G], k1l[G], k2z[G], k2v[G], k2l[G], k3z[G], k3v[G], k3l[G], sz[G], sv[G], sl[G];
  M ok[G];
  for (int g = 0; g < G; ++g) {
    rhs(p, y, g, y.z.g[g], y.v.g[g], y.lambda.g[g], &k1z[g], &k1v[g], &k1l[g]);
    const V c = 0.5 * y.h.g[g];
    sz[g] = y.z.g[g] + c * k1z[g], sv[g] = y.v.g[g] + c * k1v[g], sl[g] = y.lambda.g[g] + c * k1l[g];
    ok[g] = admissible(p, g, sz[g], sv[g], sl[g]);
  }
  for (int g = 0; g < G; ++g) {
    rhs(p, y, g, sz[g], sv[g], sl[g], &k2z[g], &k2v[g], &k2l[g]);
    const V c = 0.5 * y.h.g[g];
    sz[g] = y.z.g[g] + c * k2z[g], sv[g] = y.v.g[g] + c * k2v[g], sl[g] = y.lambda.g[g] + c * k2l[g];
    ok[g] &= admissible(p, g, sz[g], sv[g], sl[g]);
  }
  for (int g = 0; g < G; ++g) {
    rhs(p, y, g, sz[g], sv[g], sl[g], &k3z[g], &k3v[g], &k3l[g]);
    const V c = y.h.g[g];
    sz[g] = y.z.g[g] + c * k3z[g], sv[g] = y.v.g[g] + c * k3v[g], sl[g] = y.lambda.g[g] + c * k3l[g];
    ok[g] &= admissible(p, g, sz[g], sv[g], sl[g]);
  }
  for (int g = 0; g < G; ++g) {
    V k4z, k4v, k4l;
    rhs(p, y, g, sz[g], sv[g], sl[g], &k4z, &k4v, &k4l);
    const V w = y.h.g[g] / 6.0;
    const V z = y.z.g[g] + w * (k1z[g] + 2.0 * k2z[g] + 2.0 * k3z[g] + k4z);
    const V v = y.v.g[g] + w * (k1v[g] + 2.0 * k2v[g] + 2.0 * k3v[g] + k4v);
    const V lambda = y.lambda.g[g] + w * (k1l[g] + 2.0 * k2l[g] + 2.0 * k3l[g] + k4l);
    ok[g] &= admissible(p, g, z, v, lambda);
    s->z.g[g] = z, s->v.g[g] = v, s->lambda.g[g] = lambda;

    const M free = y.free.g[g];
    const V v0 = y.v.g[g];
    const M turn = free & (((v0 > 0.0) & (v < 0.0)) | ((v0 < 0.0) & (v > 0.0)));
    // RelayDynamics::events<true>: an event is due where an active function is ≤ 0. A held lane's function is
    // net_force(stop, 0, λ), negated at the closed stop.
    const V force = -p.k_s.g[g] * (y.stop.g[g] - p.z_s.g[g]) - p.c.g[g] * 0.0 - 0.5 * p.k_g.g[g] * lambda * lambda;
    const V leave = y.closed.g[g] ? -force : force;
    const V g_closed = z - p.z_min.g[g];
    const V g_open = p.z_max.g[g] - z;
    const V g_take_off = -(z - p.z_min.g[g] - p.resolution.g[g]);
    const V g_near = z - p.z_min.g[g] - p.near_gap.g[g];
    const M free_event = (g_closed <= 0.0) | (g_open <= 0.0) | (y.armed.g[g] & (g_take_off <= 0.0)) |
                         (y.near.g[g] & (g_near <= 0.0));
    const M event = free ? free_event : (leave <= 0.0);
    s->plain.g[g] = ok[g] & ~turn & ~event;
  }
}

}  // namespace

bool RelayBatch::eligible(const SimulatedRelay& relay) {
  const SimOptions& o = relay.options_;
  return o.integrator == Integrator::fast && o.substeps == 1 && !o.effects.driver.active() &&
         !o.effects.dynamics.active() && !o.effects.current_sensor.active();
}

void RelayBatch::execute(std::span<SimulatedRelay* const> relays, std::span<const std::span<const double>> u,
                         std::span<const std::int64_t> operations, std::span<Capture* const> out,
                         std::span<PlantFault> faults, Stats* stats) {
  Stats local;
  Stats& st = stats != nullptr ? *stats : local;
  // The lanes: eligible relays with a playable profile. The others run their own execute() (which refuses a
  // profile of the wrong length or with a non-finite sample, as it would alone).
  SimulatedRelay* lane[L];
  std::size_t index[L];
  int n_lanes = 0;
  for (std::size_t r = 0; r < relays.size(); ++r) {
    SimulatedRelay& relay = *relays[r];
    const int n = relay.timeline_.samples();
    if (n_lanes < L && eligible(relay) && static_cast<int>(u[r].size()) == n) {
      // A profile that prepare() refuses leaves its fault, which is what execute() would return.
      faults[r] = relay.prepare(u[r], operations[r]);
      if (faults[r].ok) {
        lane[n_lanes] = &relay;
        index[n_lanes++] = r;
      }
      continue;
    }
    faults[r] = relay.execute(u[r], operations[r], out[r]);
    ++st.scalar_operations;
  }
  if (n_lanes == 0) return;

  // Each lane's constants; lanes beyond n_lanes repeat the last (their results are ignored).
  Params p;
  FastIntegrator* fi[L];
  for (int l = 0; l < L; ++l) {
    SimulatedRelay& relay = *lane[std::min(l, n_lanes - 1)];
    fi[l] = static_cast<FastIntegrator*>(relay.integrator_.get());
    const detail::RelayDynamics& d = fi[l]->dynamics();
    p.R_g0.set(l, d.p.R_g0), p.k_g.set(l, d.p.k_g), p.R_c0.set(l, d.p.R_c0);
    p.inv_lambda_sat.set(l, d.circuit.inv_lambda_sat), p.lambda_sat.set(l, d.p.lambda_sat), p.R.set(l, d.p.R);
    p.k_s.set(l, d.p.k_s), p.z_s.set(l, d.p.z_s), p.c.set(l, d.p.c), p.inv_m.set(l, d.inv_m);
    p.z_min.set(l, d.p.z_min), p.z_max.set(l, d.p.z_max), p.resolution.set(l, d.contact.resolution);
    p.near_gap.set(l, d.contact.near_gap);
  }

  // SimulatedRelay::run and play_with<true>, lane by lane where they are per lane, the window's steps together.
  std::vector<NoiseStream> noise;
  noise.reserve(static_cast<std::size_t>(n_lanes));
  for (int l = 0; l < n_lanes; ++l) {
    SimulatedRelay& relay = *lane[l];
    const std::size_t r = index[l];
    noise.emplace_back(relay.options_.noise_seed, relay.options_.device_index, static_cast<std::uint64_t>(operations[r]));
    out[r]->operation = operations[r];
    relay.begin_play(u[r].size(), nullptr, out[r]);
  }
  const Timeline& timeline = lane[0]->timeline_;
  const int n = timeline.samples();
  States y;
  Step s;
  for (int k = 0; k < n; ++k) {
    const auto ks = static_cast<std::size_t>(k);
    const double t_end = timeline.t(k + 1);
    bool one_step[L];
    for (int l = 0; l < L; ++l) {
      const int from = std::min(l, n_lanes - 1);
      SimulatedRelay& relay = *lane[from];
      const HybridIntegrator& hi = *fi[l];
      const detail::State& x = hi.state();
      const double u_k = u[index[from]][ks];
      if (l < n_lanes) {
        const double i_m = hi.dynamics().circuit.magnetizing_current(x[0], x[2]);
        relay.trace_.z[ks] = x[0];
        relay.trace_.v[ks] = x[1];
        relay.trace_.lambda[ks] = x[2];
        relay.trace_.i[ks] = i_m;
        relay.trace_.u[ks] = u_k;
        out[index[l]]->i[ks] = relay.sensor_.digitise(i_m, noise[static_cast<std::size_t>(l)]);
      }
      // advance_with<true>: one step of h = min(h_, t_end − t) ends the interval when t + h reaches t_end
      // within its 1e-15 s; otherwise the lane's own integrator takes the interval.
      const double t = hi.t();
      const double h = std::min(fi[l]->step(), t_end - t);
      one_step[l] = t_end - t > 1e-15 && !(t_end - (t + h) > 1e-15);
      const Mode mode = hi.mode();
      y.z.set(l, x[0]), y.v.set(l, x[1]), y.lambda.set(l, x[2]), y.h.set(l, h), y.u.set(l, u_k);
      y.free.set(l, mode == Mode::free);
      y.closed.set(l, mode == Mode::held_closed);
      y.stop.set(l, mode == Mode::held_closed ? hi.dynamics().p.z_min : hi.dynamics().p.z_max);
      y.armed.set(l, hi.armed_take_off());
      y.near.set(l, hi.near_pending());
    }
    rk4(p, y, &s);
    for (int l = 0; l < n_lanes; ++l) {
      if (one_step[l] && s.plain[l]) {
        fi[l]->end_interval_at({s.z[l], s.v[l], s.lambda[l]}, t_end);
        ++st.lockstep_steps;
      } else {
        fi[l]->integrate_interval(t_end, AppliedVoltage::constant(u[index[l]][ks]), false, &lane[l]->trace_);
        ++st.scalar_intervals;
      }
    }
  }
  for (int l = 0; l < n_lanes; ++l) {
    SimulatedRelay& relay = *lane[l];
    const std::size_t r = index[l];
    relay.trace_.closed_in_window = fi[l]->mode() == Mode::held_closed;
    relay.pull_in_and_finish<true>(0.0);
    relay.conclude(u[r], nullptr, noise[static_cast<std::size_t>(l)], out[r]);
    faults[r] = {};
  }
}

}  // namespace r2r
