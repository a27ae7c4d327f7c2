#include "progress_meter.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace r2r::sim {

ProgressMeter::ProgressMeter(std::string what, bool bar, double line_period_s)
    : what_(std::move(what)), bar_(bar), line_period_s_(line_period_s) {}

bool ProgressMeter::stderr_is_tty() { return ::isatty(STDERR_FILENO) == 1; }

std::string ProgressMeter::duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const auto t = static_cast<long long>(std::llround(s));
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%lldh%02lldm", t / 3600, (t % 3600) / 60);
  else if (t >= 60)
    std::snprintf(buf, sizeof buf, "%lldm%02llds", t / 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%llds", t);
  return buf;
}

std::string ProgressMeter::describe(const RunProgress& p) {
  const double fraction =
      p.operations_total > 0 ? static_cast<double>(p.operations_done) / static_cast<double>(p.operations_total) : 1.0;
  const double rate = p.elapsed_s > 0 ? static_cast<double>(p.operations_done) / p.elapsed_s : 0.0;
  const double eta = rate > 0 ? static_cast<double>(p.operations_total - p.operations_done) / rate : NAN;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%5.1f %% %lld/%lld ops, %.1f kops/s, elapsed %s, ETA %s", 100.0 * fraction,
                static_cast<long long>(p.operations_done), static_cast<long long>(p.operations_total), rate / 1e3,
                duration(p.elapsed_s).c_str(), p.operations_done > 0 ? duration(eta).c_str() : "?");
  return buf;
}

void ProgressMeter::update(const RunProgress& p) {
  if (bar_) {
    constexpr int kWidth = 30;
    const double fraction =
        p.operations_total > 0 ? static_cast<double>(p.operations_done) / static_cast<double>(p.operations_total) : 1.0;
    const int filled = static_cast<int>(std::lround(fraction * kWidth));
    std::string bar(static_cast<std::size_t>(std::max(0, std::min(kWidth, filled))), '#');
    bar.resize(kWidth, '.');
    // \r and an erase-to-end so that a shorter line leaves no residue.
    std::fprintf(stderr, "\r%s [%s] %s\033[K", what_.c_str(), bar.c_str(), describe(p).c_str());
    std::fflush(stderr);
    drawn_ = true;
    return;
  }
  const bool done = p.operations_done >= p.operations_total;
  if (p.elapsed_s - last_line_s_ < line_period_s_ && !done) return;
  if (done && drawn_) return;  // the final line once
  last_line_s_ = p.elapsed_s;
  std::fprintf(stderr, "%s: %s\n", what_.c_str(), describe(p).c_str());
  drawn_ = done;
}

void ProgressMeter::finish() {
  if (bar_ && drawn_) std::fprintf(stderr, "\n");
  drawn_ = false;
}

}  // namespace r2r::sim
