// Several simulated relays played at once, bit for bit as each one's own execute() plays it.
//
// One relay's RK4 step is a chain of dependent arithmetic (four right-hand sides, each waiting on a division),
// so a single device leaves most of the core idle. Here up to kLanes relays (each its own device, state, hybrid
// mode, events and profile) advance together sample by sample through the window: the common case of a sample
// interval, one RK4 step that stays admissible, has no velocity reversal and ends with no event function at or
// below zero, is computed for all lanes at once (the same IEEE operations in the same order as
// FastIntegrator::rk4 and rk4_held, so each lane gets the scalar bits). A lane whose interval is anything else
// (an impact, a bounce, a take-off, t_near, leaving a stop, a refined step) finishes that interval in its own
// integrator from where it stands, which is exactly what the scalar loop does; the pull-in after the window runs
// in the lanes the same way. Only the plain plant of §2 on the fast integrator at one step per sample (the Monte
// Carlo's) joins the lanes: any other relay runs its own execute().
//
// The lock-step step comes in two vector widths with the same bits: 2 doubles (SSE2, every x86-64 CPU) and 4
// doubles (AVX2), chosen at run time by what the CPU has; R2R_SIMD=sse2 in the environment forces the first.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "r2r/plant/simulated_relay.hpp"

namespace r2r {

class RelayBatch {
 public:
  static constexpr int kLanes = 8;

  // The vector width of the lock-step step. Both give every lane the bits of the relay's own execute().
  enum class Simd { sse2, avx2 };
  static const char* name(Simd simd);  // "sse2", "avx2"
  // Whether this CPU (and build) can run `simd`: sse2 always, avx2 on an x86-64 CPU with AVX2.
  static bool available(Simd simd);
  // The width execute() uses unless told: simd_for(getenv("R2R_SIMD"), available(Simd::avx2)), read once; a
  // warning (a bad value) goes to stderr once.
  static Simd simd();
  // The choice for a setting of R2R_SIMD: unset, empty or "auto", the widest available; "sse2"; "avx2" where
  // available. Anything else, or avx2 where the CPU lacks it, falls back to the widest available and says why in
  // *warning (empty otherwise).
  static Simd simd_for(const char* setting, bool avx2_available, std::string* warning);

  // What the lanes did, summed over lanes (for tests and the performance notes).
  struct Stats {
    std::int64_t lockstep_steps = 0;    // sample intervals taken by the lock-step step
    std::int64_t scalar_intervals = 0;  // window intervals finished by the lane's own integrator
    std::int64_t scalar_operations = 0; // relays that ran their own execute() (not eligible)
    std::int64_t pull_in_lockstep_steps = 0;    // pull-in intervals taken by the lock-step step
    std::int64_t pull_in_scalar_intervals = 0;  // pull-in intervals finished by the lane's own integrator
  };

  // Whether `relay` can join the lanes: voltage actuation on the plain plant of §2 (no effect of §11 that acts
  // within an operation), the fast integrator at one step per sample.
  static bool eligible(const SimulatedRelay& relay);

  // faults[l] = relays[l]->execute(u[l], operations[l], out[l]) for every l (at most kLanes), with the same
  // captures and traces bit for bit. All relays must share one timeline. `width` must be available().
  static void execute(std::span<SimulatedRelay* const> relays, std::span<const std::span<const double>> u,
                      std::span<const std::int64_t> operations, std::span<Capture* const> out,
                      std::span<PlantFault> faults, Stats* stats = nullptr, Simd width = simd());
};

}  // namespace r2r
