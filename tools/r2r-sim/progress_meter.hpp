// Progress of a long run on stderr: a bar redrawn in place with the rate (operations per second) and the ETA
// when stderr is a terminal (or when asked), otherwise a plain line every few seconds, so that a log file or a
// Slurm output stays readable.
#pragma once

#include <cstdint>
#include <string>

#include "r2r/experiment/montecarlo_runner.hpp"

namespace r2r::sim {

class ProgressMeter {
 public:
  // `bar`: redraw a bar with '\r' (else plain lines every `line_period_s`). `what` prefixes every line.
  ProgressMeter(std::string what, bool bar, double line_period_s = 5.0);
  // Whether stderr is a terminal (the default for `bar`).
  static bool stderr_is_tty();

  void update(const RunProgress& p);
  // Ends the bar's line (no-op in plain mode).
  void finish();

  // "1h02m", "4m12s", "37s".
  static std::string duration(double seconds);
  // One line: "43.2 % 1234567/2400000 ops, 28.1 kops/s, ETA 4m12s".
  static std::string describe(const RunProgress& p);

 private:
  std::string what_;
  bool bar_;
  double line_period_s_;
  double last_line_s_ = -1e300;
  bool drawn_ = false;
};

}  // namespace r2r::sim
