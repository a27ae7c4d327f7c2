// The progress line of `r2r-sim run` on stderr: operation k of K, the rate, the time left (the total time on the
// last line), the current J and NRMSE_z. Redrawn in
// place ('\r') at most five times a second when stderr is a terminal, otherwise one plain line every five seconds
// (a log file stays readable), and a last line at the end.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace r2r::sim {

class RunProgress {
 public:
  // `what` starts every line ("run", "run nelder_mead").
  RunProgress(std::int64_t total, bool enabled, std::string what = "run");
  void update(std::int64_t k, double J, double nrmse_z);
  void finish();

 private:
  void draw(std::int64_t k, double J, double nrmse_z, bool last);

  std::int64_t total_;
  std::string what_;
  bool enabled_, tty_;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool drawn_ = false;
  std::int64_t k_ = 0;
  double J_ = 0, nrmse_z_ = 0;
};

}  // namespace r2r::sim
