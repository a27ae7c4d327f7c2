#include "interrupt.hpp"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

namespace r2r::sim {

namespace {

std::atomic<bool> g_interrupt{false};

extern "C" void on_signal(int sig) {
  if (g_interrupt.exchange(true) && sig == SIGINT) ::_exit(130);
}

}  // namespace

std::atomic<bool>& interrupt_flag() { return g_interrupt; }

SignalGuard::SignalGuard() {
  g_interrupt.store(false);
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, &old_int_);
  ::sigaction(SIGTERM, &sa, &old_term_);
}

SignalGuard::~SignalGuard() {
  // An interrupted run is on its way out (it reports and exits 5): a repeated SIGTERM that arrives after this
  // scope, e.g. sent a moment later through a second path, must not kill it first with the default action.
  if (g_interrupt.load()) return;
  ::sigaction(SIGINT, &old_int_, nullptr);
  ::sigaction(SIGTERM, &old_term_, nullptr);
}

void wait_for_interrupt() {
  sigset_t block, old;
  sigemptyset(&block);
  sigaddset(&block, SIGINT);
  sigaddset(&block, SIGTERM);
  ::pthread_sigmask(SIG_BLOCK, &block, &old);
  sigdelset(&old, SIGINT);
  sigdelset(&old, SIGTERM);
  while (!g_interrupt.load()) ::sigsuspend(&old);
  ::pthread_sigmask(SIG_UNBLOCK, &block, nullptr);
}

bool no_records_yet(const std::filesystem::path& dir) {
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec))
    if (it->path().extension() == ".rec") return false;
  return true;
}

}  // namespace r2r::sim
