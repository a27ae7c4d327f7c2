// The preallocated buffers that travel between the daemon's threads: plans (worker → plant thread) and
// operations in flight (plant thread → worker). Each is owned by exactly one thread at a time; ownership moves
// with the pointer through an SpscRing. Sized once at start (the timeline's sample count), then only copied
// into, so the plant thread's path does not allocate.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <string_view>

#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/plant/plant.hpp"
#include "r2r/plant/relay_state.hpp"

namespace r2r::daemon {

// A short text that crosses threads without allocating (reasons, plant errors).
struct FixedText {
  std::array<char, 240> s{};
  void set(std::string_view v) {
    const std::size_t n = std::min(v.size(), s.size() - 1);
    std::memcpy(s.data(), v.data(), n);
    s[n] = '\0';
  }
  std::string_view view() const { return {s.data(), std::strlen(s.data())}; }
  bool empty() const { return s[0] == '\0'; }
};

enum class PlanKind : std::uint8_t {
  next,  // the strategy's ask for the next operation (told when played)
  best,  // the best θ̂ so far: served when the next is not ready, or while paused (never told)
  safe,  // constant rated voltage: served while the alarm is raised (never told)
};

// What an operation actually played.
enum class PlayedKind : std::uint8_t {
  planned,  // the strategy's ask (or its §7 fallback): told
  late,     // the next profile was not ready: best θ̂, not told
  paused,   // adaptation paused: best θ̂, not told
  safe,     // alarm raised: constant rated voltage, not told
  unknown,  // a driver's capture replayed after a restart whose profile matches none known: recorded, not told
};
const char* to_string(PlayedKind k);

struct PlanSlot {
  PlanKind kind = PlanKind::next;
  PlannedOperation planned;  // planned.fallback_reason is not copied across threads: see `reason`
  std::uint32_t crc = 0;     // proto::profile_crc of planned.profile.u
  FixedText reason;          // why the asked θ̂ was not used ("" when it was)
  std::int64_t planned_ns = 0;

  explicit PlanSlot(int samples) {
    planned.profile.resize(samples);
    planned.u_coil.reserve(static_cast<std::size_t>(samples));  // a chain's pre-compensation: no allocation
  }
};

struct OpSlot {
  std::int64_t operation = 0;
  PlayedKind kind = PlayedKind::planned;
  PlannedOperation planned;  // what was played (copied from the plan)
  std::uint32_t crc = 0;
  FixedText reason;
  Capture capture;           // what came back
  bool has_truth = false;    // sim plant: the ground truth of the operation
  SimTrace truth;
  Rho truth_rho;
  std::int64_t served_ns = 0, captured_ns = 0;  // CLOCK_MONOTONIC
  int attempts = 0;          // times played (an operation is served again after a plant error)
  bool replayed = false;     // a driver's capture received after a daemon restart
  ClosedDetection closed;    // what r2rd reads of the armature at t_f (the worker fills it: read_armature())

  explicit OpSlot(int samples) {
    planned.profile.resize(samples);
    planned.u_coil.reserve(static_cast<std::size_t>(samples));
    capture.i.resize(static_cast<std::size_t>(samples));
    // The ground truth is copied in on the plant thread: room for it now, not there (and for the voltage a
    // flux loop applied).
    const auto n = static_cast<std::size_t>(samples);
    capture.u.reserve(n);
    truth.z.reserve(n), truth.v.reserve(n), truth.lambda.reserve(n), truth.i.reserve(n);
    truth.u.reserve(n), truth.lambda_hat.reserve(n);
    truth.impacts.reserve(256), truth.take_offs.reserve(256);
  }
};

// Copies what the plant thread needs of a plan into an operation slot. Same sizes on both sides: vector copy
// assignment reuses the existing storage, so this does not allocate.
inline void copy_plan(const PlanSlot& from, OpSlot* to) {
  const PlannedOperation& a = from.planned;
  PlannedOperation& b = to->planned;
  b.operation = a.operation;
  b.asked = a.asked;
  b.used = a.used;
  b.fallback = a.fallback;
  b.asked_in_bounds = a.asked_in_bounds;
  b.asked_feasible = a.asked_feasible;
  std::copy(a.profile.u.begin(), a.profile.u.end(), b.profile.u.begin());
  std::copy(a.profile.u_ff.begin(), a.profile.u_ff.end(), b.profile.u_ff.begin());
  std::copy(a.profile.y1_hat.begin(), a.profile.y1_hat.end(), b.profile.y1_hat.begin());
  std::copy(a.profile.y2_hat.begin(), a.profile.y2_hat.end(), b.profile.y2_hat.begin());
  std::copy(a.profile.x3_ref.begin(), a.profile.x3_ref.end(), b.profile.x3_ref.begin());
  b.u_coil.assign(a.u_coil.begin(), a.u_coil.end());  // reserved: empty (no chain's driver) or the window's
  b.profile.clipped = a.profile.clipped;
  to->crc = from.crc;
  to->reason = from.reason;
}

}  // namespace r2r::daemon
