#include "realtime.hpp"

#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstring>

namespace r2r::daemon {

namespace {
std::string limit_text(int resource) {
  rlimit r{};
  if (::getrlimit(resource, &r) != 0) return "unknown";
  return r.rlim_cur == RLIM_INFINITY ? "unlimited" : std::to_string(r.rlim_cur);
}
}  // namespace

bool lock_memory(std::string* why) {
  if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return true;
  const int e = errno;
  *why = std::string("mlockall refused: ") + std::strerror(e) + " (RLIMIT_MEMLOCK " + limit_text(RLIMIT_MEMLOCK) +
         " bytes; under systemd set LimitMEMLOCK=infinity, or grant CAP_IPC_LOCK)";
  return false;
}

bool make_fifo(pthread_t thread, int priority, std::string* why) {
  sched_param p{};
  p.sched_priority = priority;
  const int e = ::pthread_setschedparam(thread, SCHED_FIFO, &p);
  if (e == 0) return true;
  *why = std::string("SCHED_FIFO priority ") + std::to_string(priority) + " refused: " + std::strerror(e) +
         " (RLIMIT_RTPRIO " + limit_text(RLIMIT_RTPRIO) +
         "; under systemd set LimitRTPRIO=99 and remove RestrictRealtime=, or grant CAP_SYS_NICE)";
  return false;
}

void prefault_stack(std::size_t bytes) {
  volatile char* stack = static_cast<volatile char*>(__builtin_alloca(bytes));
  for (std::size_t k = 0; k < bytes; k += 4096) stack[k] = 0;
}

}  // namespace r2r::daemon
