// What the daemon's three threads share (docs/daemon.md, "Threads"):
//   plant thread (executor)  — plays profiles, collects captures; never locks, allocates or logs on its path;
//   adaptation worker        — metrics, tell, ask, profiles, records;
//   supervisor               — signals, control socket, persistence, watchdog.
// Hand-offs between the plant thread and the others are SpscRings of pointers to preallocated slots plus
// eventfd wake-ups (a write(2), no lock); the worker and the supervisor also exchange richer messages through
// mutex-protected bounded queues, which the plant thread never touches.
#pragma once

#include <sys/eventfd.h>
#include <sys/types.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <string>

#include "driver_protocol.hpp"
#include "operation_slots.hpp"
#include "r2r/plant/simulated_relay.hpp"
#include "spsc_ring.hpp"

namespace r2r::daemon {

// An eventfd used as a wake-up: signal() from any thread, wait with poll() on fd(), drain() after waking.
// Pinned (the fd is shared by reference).
class WakeUp {
 public:
  WakeUp() : fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}
  ~WakeUp() {
    if (fd_ >= 0) ::close(fd_);
  }
  WakeUp(const WakeUp&) = delete;
  WakeUp& operator=(const WakeUp&) = delete;
  int fd() const { return fd_; }
  void signal() const {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(fd_, &one, sizeof one);
  }
  void drain() const {
    std::uint64_t v = 0;
    [[maybe_unused]] const ssize_t n = ::read(fd_, &v, sizeof v);
  }

 private:
  int fd_;
};

// A plant event for the supervisor's log and the control socket's subscribers.
struct PlantEvent {
  enum class Kind : std::uint8_t {
    connected,     // a driver attached (text: its name)
    disconnected,  // the driver went away
    error,         // a plant error: timeout, disconnect mid-operation, bad capture, protocol error
    driver_fault,  // the driver reported a fault
    info,          // anything else worth a log line (duplicates, replays)
  };
  Kind kind = Kind::info;
  std::int64_t operation = 0;
  FixedText text;
};
const char* to_string(PlantEvent::Kind k);

struct Ack {
  std::int64_t operation = 0;
};

// What the driver side checks a driver's values and capabilities against (docs/driver-protocol.md, "What r2rd
// checks"), taken from the config at start and again at each reload (ExecutorReconfig).
struct DriverLimits {
  double u_min = -30.0, u_max = 30.0;  // V, `supply`: the rails told in the welcome; applied voltages within them
  double max_impact_speed = 10.0;      // m/s, daemon.driver.max_impact_speed
  double R_nominal = 0.0;              // Ω, the configured device's R (the power-up R̂ must be near it)
  double R_hat_factor = 2.0;           // daemon.safety.R_hat_factor: how near
  bool needs_impact_sensor = false;    // the strategy reads v_c (r2r_dm): a driver without a sensor is refused
  std::string strategy_id;             // named in that refusal
};

// Executor-side changes decided by the worker at an operation boundary (reload): applied by the plant thread
// when no operation is in flight, then handed back for the worker to free.
struct ExecutorSettings {
  int trigger = 0;              // Trigger
  double rate = 10.0;           // Hz
  double capture_timeout = 1.0; // s
  double idle_timeout = 30.0;   // s
  double heartbeat_interval = 1.0;
  bool pull_in_always = true;
  double pull_in_voltage = 30.0;
  double pull_in_duration = 10e-3;
  int max_unacked = 4;
  double budget = 1e-3;         // s after a capture that the plant waits, at most, for the strategy's next plan
  uid_t driver_uid = static_cast<uid_t>(-1);  // who may attach as the driver: this user ...
  gid_t driver_gid = static_cast<gid_t>(-1);  // ... or a member of this group
  double f_s = 100e3;
  int samples = 800;
  bool flux_actuation = false;  // actuation: flux (the driver's loop tracks x3_ref; the safe profile stays a voltage)
};

struct ExecutorReconfig {
  ExecutorSettings settings;
  SimulatedRelay* plant = nullptr;  // sim: the new plant (the executor hands back the old one in its place)
  bool has_limits = false;          // socket: the driver limits of the new config (swapped with the executor's,
  DriverLimits limits;              // so the plant thread neither allocates nor frees)
};

struct ExecutorMessage {
  enum class Kind : std::uint8_t { operation, power_up_resistance, driver_chain };
  Kind kind = Kind::operation;
  OpSlot* slot = nullptr;
  double R_hat = 0;
  proto::HelloChain chain = {};  // driver_chain: what the attached driver's hello said of its chain (NaN: not known)
};

struct Shared {
  WakeUp wake_executor, wake_worker, wake_supervisor;

  // worker → plant thread
  SpscRing<PlanSlot*, 4> next_plans;
  SpscRing<PlanSlot*, 4> best_plans;
  SpscRing<PlanSlot*, 4> safe_plans;
  SpscRing<OpSlot*, 16> returned_ops;
  SpscRing<ExecutorReconfig*, 4> reconfigs;
  // plant thread → worker
  SpscRing<ExecutorMessage, 32> to_worker;
  SpscRing<PlanSlot*, 16> returned_plans;
  SpscRing<ExecutorReconfig*, 4> returned_reconfigs;
  // supervisor → plant thread
  SpscRing<Ack, 64> acks;
  // plant thread → supervisor
  SpscRing<PlantEvent, 64> plant_events;
  std::atomic<std::int64_t> plant_events_dropped{0};

  std::atomic<bool> stop{false};           // finish the operation in flight, then end
  std::atomic<bool> executor_done{false};
  std::atomic<bool> worker_done{false};
  std::atomic<bool> paused{false};         // supervisor: pause/resume
  std::atomic<bool> safe_mode{false};      // worker: alarm raised
  std::atomic<std::int64_t> heartbeat_ns{0};       // plant thread, CLOCK_MONOTONIC
  std::atomic<std::int64_t> operate_requests{0};   // sim, manual: operations asked for by `operate`
  std::atomic<std::int64_t> operation_limit{-1};   // new operation ids this run (-1: unlimited)
  std::atomic<std::int64_t> operations_served{0};  // new operation ids handed to the worker this run
  std::atomic<std::int64_t> last_durable{0};
  std::atomic<std::int64_t> next_operation{1};     // the id the next new operation gets
  // plant status for `status`
  std::atomic<bool> driver_connected{false};
  std::atomic<std::int64_t> plant_errors{0};
  std::atomic<std::int64_t> in_flight{0};          // operation being played (0: none)
  std::atomic<std::int64_t> driver_refused{0};     // driver connections refused for their credentials
};

}  // namespace r2r::daemon
