#include "run_progress.hpp"

#include <unistd.h>

#include <cstdio>
#include <string>

#include "progress_meter.hpp"

namespace r2r::sim {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kTtyPeriod = 0.2;   // s between redraws on a terminal
constexpr double kLinePeriod = 5.0;  // s between lines otherwise

double seconds_between(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

}  // namespace

RunProgress::RunProgress(std::int64_t total, bool enabled, std::string what)
    : total_(total), what_(std::move(what)), enabled_(enabled), tty_(::isatty(STDERR_FILENO) == 1), start_(Clock::now()), last_draw_(start_) {}

void RunProgress::update(std::int64_t k, double J, double nrmse_z) {
  k_ = k, J_ = J, nrmse_z_ = nrmse_z;
  if (!enabled_) return;
  if (seconds_between(last_draw_, Clock::now()) < (tty_ ? kTtyPeriod : kLinePeriod)) return;
  draw(k, J, nrmse_z, false);
}

void RunProgress::finish() {
  if (enabled_) draw(k_, J_, nrmse_z_, true);
}

void RunProgress::draw(std::int64_t k, double J, double nrmse_z, bool last) {
  const Clock::time_point now = Clock::now();
  last_draw_ = now;
  const double elapsed = seconds_between(start_, now);
  const double rate = elapsed > 0 ? static_cast<double>(k) / elapsed : 0.0;
  // The time left at the rate so far (operations of one run cost about the same); the total on the last line.
  const std::string when = last ? "in " + ProgressMeter::duration(elapsed)
                                : "ETA " + (rate > 0 ? ProgressMeter::duration(static_cast<double>(total_ - k) / rate)
                                                     : std::string("?"));
  std::fprintf(stderr, "%s%s: operation %lld/%lld (%.0f %%), %.1f ops/s, %s, J = %.3e A^2*s, NRMSE_z = %.3e%s",
               tty_ && drawn_ ? "\r" : "", what_.c_str(), static_cast<long long>(k), static_cast<long long>(total_),
               total_ > 0 ? 100.0 * static_cast<double>(k) / static_cast<double>(total_) : 100.0, rate, when.c_str(), J,
               nrmse_z, !tty_ ? "\n" : last ? "\033[K\n" : "\033[K");
  std::fflush(stderr);
  drawn_ = true;
}

}  // namespace r2r::sim
