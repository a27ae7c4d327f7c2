// How the long-running subcommands (montecarlo, robustness) stop on request: SIGINT/SIGTERM set one flag that the
// runner polls between work units; the units in flight finish, complete chunks are on disk, the command exits 5.
// A SIGINT after the first signal (Ctrl-C twice) exits at once with 130. A repeated SIGTERM changes nothing: a
// batch system may deliver it to every process of the job and through the job script as well, and follows it
// with SIGKILL when it stops waiting.
#pragma once

#include <atomic>
#include <csignal>
#include <filesystem>

namespace r2r::sim {

// The flag the signals set (process-wide).
std::atomic<bool>& interrupt_flag();

// Installs the handlers for its lifetime (and clears the flag); restores the previous ones after, unless a signal
// came: then they stay until the process exits, so that a repeated SIGTERM cannot kill the interrupted run.
class SignalGuard {
 public:
  SignalGuard();
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;
  ~SignalGuard();

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

// Blocks until SIGINT or SIGTERM has been received (the --hold-after-devices test hook). sigsuspend unblocks and
// waits in one step, so a signal that arrives between the check and the wait is not missed.
void wait_for_interrupt();

// Whether `dir` holds no record file (*.rec) at any depth yet: a run with nothing to resume.
bool no_records_yet(const std::filesystem::path& dir);

}  // namespace r2r::sim
