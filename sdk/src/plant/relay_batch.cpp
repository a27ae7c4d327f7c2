#include "r2r/plant/relay_batch.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "fast_integrator.hpp"
#include "lane_step.hpp"
#include "r2r/model/noise.hpp"

namespace r2r {

namespace {

constexpr int L = RelayBatch::kLanes;
static_assert(L == lanes::kLanes);

// The lane step of the width asked for (lane_step.hpp); never an AVX2 kernel on a CPU without AVX2.
lanes::StepKernel kernel(RelayBatch::Simd width) {
  if (!RelayBatch::available(width))
    throw std::invalid_argument(std::string("RelayBatch: this CPU (or build) cannot run the ") +
                                RelayBatch::name(width) + " lane step");
#ifdef R2R_LANES_AVX2
  if (width == RelayBatch::Simd::avx2) return lanes::step_avx2;
#endif
  return lanes::step_sse2;
}

}  // namespace

const char* RelayBatch::name(Simd simd) { return simd == Simd::avx2 ? "avx2" : "sse2"; }

bool RelayBatch::available(Simd simd) {
  if (simd == Simd::sse2) return true;
#ifdef R2R_LANES_AVX2
  // GCC's and Clang's check reads CPUID and, for AVX, that the OS saves the YMM registers (XGETBV).
  return __builtin_cpu_supports("avx2") != 0;
#else
  return false;
#endif
}

RelayBatch::Simd RelayBatch::simd_for(const char* setting, bool avx2_available, std::string* warning) {
  warning->clear();
  const Simd widest = avx2_available ? Simd::avx2 : Simd::sse2;
  const std::string s = setting != nullptr ? setting : "";
  if (s.empty() || s == "auto") return widest;
  if (s == "sse2") return Simd::sse2;
  if (s == "avx2") {
    if (avx2_available) return Simd::avx2;
    *warning = "R2R_SIMD=avx2: this CPU (or build) has no AVX2; using sse2";
    return Simd::sse2;
  }
  *warning = "R2R_SIMD=" + s + ": expected auto, sse2 or avx2; using " + name(widest);
  return widest;
}

RelayBatch::Simd RelayBatch::simd() {
  static const Simd chosen = [] {
    std::string warning;
    const Simd s = simd_for(std::getenv("R2R_SIMD"), available(Simd::avx2), &warning);
    if (!warning.empty()) std::fprintf(stderr, "warning: %s\n", warning.c_str());
    return s;
  }();
  return chosen;
}

bool RelayBatch::eligible(const SimulatedRelay& relay) {
  const SimOptions& o = relay.options_;
  return o.integrator == Integrator::fast && o.substeps == 1 && !o.effects.driver.active() &&
         !o.effects.dynamics.active() && !o.effects.current_sensor.active();
}

void RelayBatch::execute(std::span<SimulatedRelay* const> relays, std::span<const std::span<const double>> u,
                         std::span<const std::int64_t> operations, std::span<Capture* const> out,
                         std::span<PlantFault> faults, Stats* stats, Simd width) {
  const lanes::StepKernel step = kernel(width);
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
  lanes::Params p;
  FastIntegrator* fi[L];
  for (int l = 0; l < L; ++l) {
    SimulatedRelay& relay = *lane[std::min(l, n_lanes - 1)];
    fi[l] = static_cast<FastIntegrator*>(relay.integrator_.get());
    const detail::RelayDynamics& d = fi[l]->dynamics();
    p.R_g0.x[l] = d.p.R_g0, p.k_g.x[l] = d.p.k_g, p.R_c0.x[l] = d.p.R_c0;
    p.inv_lambda_sat.x[l] = d.circuit.inv_lambda_sat, p.lambda_sat.x[l] = d.p.lambda_sat, p.R.x[l] = d.p.R;
    p.k_s.x[l] = d.p.k_s, p.z_s.x[l] = d.p.z_s, p.c.x[l] = d.p.c, p.inv_m.x[l] = d.inv_m;
    p.z_min.x[l] = d.p.z_min, p.z_max.x[l] = d.p.z_max, p.resolution.x[l] = d.contact.resolution;
    p.near_gap.x[l] = d.contact.near_gap;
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
  // A sensor without noise and ADC reads the current as it is (CurrentSensor::digitise is then the identity).
  bool ideal[L];
  for (int l = 0; l < n_lanes; ++l) ideal[l] = lane[l]->sensor_.exact();
  const Timeline& timeline = lane[0]->timeline_;
  const int n = timeline.samples();
  lanes::States y;
  lanes::Step s;
  bool one_step[L];
  // Each lane's state at the start of the interval ending at t_end under its voltage u_of(l), and the lock-step
  // step from it.
  auto step_lanes = [&](double t_end, auto u_of) {
    for (int l = 0; l < L; ++l) {
      const HybridIntegrator& hi = *fi[l];
      const detail::State& x = hi.state();
      // advance_with<true>: one step of h = min(h_, t_end − t) ends the interval when t + h reaches t_end
      // within its 1e-15 s; otherwise the lane's own integrator takes the interval.
      const double t = hi.t();
      const double h = std::min(fi[l]->step(), t_end - t);
      one_step[l] = t_end - t > 1e-15 && !(t_end - (t + h) > 1e-15);
      const Mode mode = hi.mode();
      y.z.x[l] = x[0], y.v.x[l] = x[1], y.lambda.x[l] = x[2], y.h.x[l] = h;
      y.u.x[l] = u_of(std::min(l, n_lanes - 1));
      y.free.x[l] = mode == Mode::free ? -1 : 0;
      y.closed.x[l] = mode == Mode::held_closed ? -1 : 0;
      y.stop.x[l] = (mode == Mode::held_closed ? hi.dynamics().p.z_min : hi.dynamics().p.z_max);
      y.armed.x[l] = hi.armed_take_off() ? -1 : 0;
      y.near.x[l] = hi.near_pending() ? -1 : 0;
    }
    step(p, y, &s);
  };
  // Lane l's interval to t_end: the lock-step's step where it is one plain step, its own integrator otherwise
  // (HybridIntegrator::integrate_interval, which stops at the closed stop when `stop_when_closed`).
  auto finish_interval = [&](int l, double t_end, bool stop_when_closed, std::int64_t* lockstep,
                             std::int64_t* scalar) {
    if (one_step[l] && s.plain.x[l] != 0) {
      fi[l]->end_interval_at({s.z.x[l], s.v.x[l], s.lambda.x[l]}, t_end);
      ++*lockstep;
    } else {
      fi[l]->integrate_interval(t_end, AppliedVoltage::constant(y.u.x[l]), stop_when_closed, &lane[l]->trace_);
      ++*scalar;
    }
  };

  // The window (SimulatedRelay::play_with<true>).
  for (int k = 0; k < n; ++k) {
    const auto ks = static_cast<std::size_t>(k);
    const double t_end = timeline.t(k + 1);
    step_lanes(t_end, [&](int l) { return u[index[l]][ks]; });
    for (int l = 0; l < n_lanes; ++l) {
      // The sample at t_k, as play_with<true> stores it, from the state the interval starts from.
      SimulatedRelay& relay = *lane[l];
      const double i_m = s.i_start.x[l];
      relay.trace_.z[ks] = y.z.x[l];
      relay.trace_.v[ks] = y.v.x[l];
      relay.trace_.lambda[ks] = y.lambda.x[l];
      relay.trace_.i[ks] = i_m;
      relay.trace_.u[ks] = y.u.x[l];
      out[index[l]]->i[ks] = ideal[l] ? i_m : relay.sensor_.digitise(i_m, noise[static_cast<std::size_t>(l)]);
      finish_interval(l, t_end, false, &st.lockstep_steps, &st.scalar_intervals);
    }
  }

  // The pull-in (SimulatedRelay::pull_in_and_finish<true>): the rated voltage, interval by interval, to each lane
  // not held closed until it is, for at most its max_duration since t_f, the end of the window.
  double t_f[L];
  bool pulling[L];
  for (int l = 0; l < n_lanes; ++l) {
    t_f[l] = fi[l]->t();
    pulling[l] = fi[l]->mode() != Mode::held_closed;
    lane[l]->trace_.closed_in_window = !pulling[l];
  }
  for (int k = n;; ++k) {
    const double t_next = timeline.t(k + 1);
    bool any = false;
    for (int l = 0; l < n_lanes; ++l) {
      pulling[l] = pulling[l] && fi[l]->mode() != Mode::held_closed &&
                   !(t_next - t_f[l] > lane[l]->pull_in_.max_duration * (1.0 + 1e-12));
      any = any || pulling[l];
    }
    if (!any) break;
    step_lanes(t_next, [&](int l) { return lane[l]->pull_in_.rated_voltage; });
    for (int l = 0; l < n_lanes; ++l)
      if (pulling[l]) finish_interval(l, t_next, true, &st.pull_in_lockstep_steps, &st.pull_in_scalar_intervals);
  }
  for (int l = 0; l < n_lanes; ++l) {
    SimulatedRelay& relay = *lane[l];
    const std::size_t r = index[l];
    fi[l]->finish(t_f[l], &relay.trace_);
    relay.conclude(u[r], nullptr, noise[static_cast<std::size_t>(l)], out[r]);
    faults[r] = {};
  }
}

}  // namespace r2r
