// The current sensor's offset, identified from the samples a capture takes before any current flows
// (docs/strategies.md, "The chain: what the current alone identifies"). The coil is an inductance: at t_0 the
// voltage has only just been applied and i(t_0⁺) = 0, so the sample i[0] reads the sensor's offset (and its
// noise) whatever the filter, and a sensor delay of d samples keeps the first d + 1 samples there. Under eddy
// currents (§11.1) the current jumps with the voltage; the profiles of §5 start from u ≈ 0, so the jump is
// u_0/R_e ≈ 0 there, and an operation whose first voltage is not small (the safe profile, an uncontrolled
// switching at the rated voltage) is not used.
//
// One sample per operation: the estimate is the running mean over operations, its uncertainty the standard
// error of that mean from the samples' own spread (Welford): 0 where every sample read the same value (an ADC
// that noise does not dither), whose step the contradiction test's `tolerance` covers. Constant in memory and
// O(1) per operation.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string>

namespace r2r {

struct SensorOffsetOptions {
  int zero_samples = 1;        // samples from t_0 that read no current (1 + the whole samples of a known delay)
  double max_first_voltage = 0.5;  // |u_0| above which an operation says nothing (an eddy loop's jump), V
  // A configured offset contradicts the estimate when they differ by more than this many uncertainties plus
  // `tolerance` (the ADC's step, the drift of an offset between operations), A.
  double sigmas = 4.0;
  double tolerance = 2e-4;
};

class SensorOffsetEstimate {
 public:
  explicit SensorOffsetEstimate(const SensorOffsetOptions& options = {}) : o_(options) {}

  // One operation's capture `i` with the coil voltage `u` of its first interval; false when it said nothing
  // (no samples, a non-finite one, a first voltage above max_first_voltage).
  bool observe(std::span<const double> i, double u0);

  bool known() const { return n_ >= 2; }
  std::int64_t samples() const { return n_; }
  double offset() const { return n_ > 0 ? mean_ : kNaN; }  // A
  // 1σ of offset(), A: the standard error of the mean; NaN until known().
  double uncertainty() const;
  // "" when `configured` (A) agrees with the estimate (or it is not known yet); else what disagrees, for
  // status, the journal and the record.
  std::string contradiction(double configured) const;
  void reset() { *this = SensorOffsetEstimate(o_); }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  SensorOffsetOptions o_;
  std::int64_t n_ = 0;
  double mean_ = 0.0, m2_ = 0.0;  // Welford
};

}  // namespace r2r
