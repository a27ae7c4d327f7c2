// Real time for the plant thread: SCHED_FIFO at a priority and all memory locked (mlockall), so that page
// faults and ordinary threads do not delay an operation. Refusals (no CAP_SYS_NICE / RLIMIT_RTPRIO, no
// RLIMIT_MEMLOCK, RestrictRealtime= under systemd) are reported in words; whether they are fatal is the
// config's decision (daemon.realtime.required).
#pragma once

#include <pthread.h>

#include <string>

namespace r2r::daemon {

struct RealtimeReport {
  bool requested = false;
  bool memory_locked = false;
  bool scheduled = false;   // SCHED_FIFO granted
  int priority = 0;
  std::string message;      // what was done or refused, and how to fix a refusal
  bool ok() const { return !requested || (memory_locked && scheduled); }
};

// mlockall(MCL_CURRENT | MCL_FUTURE): call before the threads start.
bool lock_memory(std::string* why);
// SCHED_FIFO at `priority` for `thread`.
bool make_fifo(pthread_t thread, int priority, std::string* why);
// Touches `bytes` of stack so that the locked thread does not fault on its first deep call.
void prefault_stack(std::size_t bytes);

}  // namespace r2r::daemon
