// The measurement chain in the model (docs/model.md, "The chain in the model"): what lies between the profile
// and the coil (the driver: gain, a drop V_d·sign(i), a first-order lag τ_u) and between the coil current and
// the samples (the current sensor: a first- or second-order anti-alias filter, gain, offset, a delay of whole
// and fractional samples). The flat model of §3 gives the coil voltage v and the current î; with a chain
//   - the profile played is the command that makes the driver put v on the coil (its interval mean): the
//     driver's stages pre-compensated, within the supply;
//   - the prediction ŷ2 is what the sensor reports of î, the current the cost compares with the capture.
// Every stage is off by default; off (every stage at identity) the profile and ŷ2 are the flat model's, bit
// for bit. The keys are model.chain.current_sensor.* and model.chain.driver.*, the names of the simulated
// plant's plant.effects.current_sensor.* and plant.effects.driver.* (docs/config.md).
#pragma once

#include <span>
#include <string>

#include "r2r/control/timeline.hpp"

namespace r2r {

struct ChainSensorOptions {
  double gain = 1.0;     // reading / current, 1
  double offset = 0.0;   // added to the reading, A
  double cutoff = 0.0;   // f_c of the anti-alias filter, Hz (0: none)
  int order = 1;         // the filter's order: 1 (one pole at f_c) or 2 (a pair at f_c with quality factor q)
  double q = 0.7071067811865476;  // second order only: Q (1/√2: Butterworth, 0.5: two coincident poles)
  double delay = 0.0;    // samples between the instant of a current and its reading, whole and fractional
  bool active() const { return gain != 1.0 || offset != 0.0 || cutoff != 0.0 || delay != 0.0; }
  // "" when usable; else "key: message" lines (keys gain, offset, cutoff, order, q, delay).
  std::string validate() const;
};

struct ChainDriverOptions {
  double gain = 1.0;  // coil voltage / command, 1
  double drop = 0.0;  // V_d, subtracted in the direction of the coil current, V
  double lag = 0.0;   // τ_u of the output's first-order lag, s (0: none)
  bool active() const { return gain != 1.0 || drop != 0.0 || lag != 0.0; }
  // "" when usable; else "key: message" lines (keys gain, drop, lag).
  std::string validate() const;
};

struct MeasurementChainOptions {
  ChainSensorOptions current_sensor;
  ChainDriverOptions driver;
  bool active() const { return current_sensor.active() || driver.active(); }
  // "" when usable; else "key: message" lines, keys relative to model.chain ("current_sensor.cutoff", ...).
  std::string validate() const;
  // One line for status and reports: "none", or e.g. "current_sensor(offset=0.002 A, cutoff=50000 Hz)
  // driver(drop=0.5 V)" with the stages that are not at identity.
  std::string text() const;
};

class MeasurementChain {
 public:
  // The options must be valid (validate() empty); the filter's discretisation is computed once here.
  MeasurementChain(const MeasurementChainOptions& options, const Timeline& timeline, const SupplyLimits& supply);

  const MeasurementChainOptions& options() const { return o_; }
  bool senses() const { return o_.current_sensor.active(); }
  bool drives() const { return o_.driver.active(); }

  // î (the flat model's current at t_k) → ŷ2 in place: the filter (exact for a current linear between the
  // samples, at rest before t_0), the gain, the delay (linear between the delayed samples; before t_0 the
  // reading of no current) and, with `offset`, the offset. Without `offset` it is the chain's linear part, the
  // map of a change of î to a change of ŷ2 (the model's sensitivities ∂ŷ2/∂θ). Does not allocate once sized.
  // `jumps` (empty, or one per sample): a current that steps where the voltage does, y[k] = i(t_k⁺) and
  // jumps[k] = i(t_k⁺) − i(t_k⁻) (the eddy loop's ε Δu/(R (1 + ε)) under a held voltage, §11.1): the filter
  // then sees the line from i(t_{k−1}⁺) to i(t_k⁻) over each interval, as the plant's sensor does.
  void sense(std::span<double> y, bool offset = true, std::span<const double> jumps = {}) const;

  // The command that puts the flat model's voltage v (held over [t_k, t_k+1)) on the coil: the lag's target
  // chosen so that its output's mean over the interval is v_k (the lag at rest at t_0), the drop added in the
  // direction of î_k, divided by the gain, within the supply. Returns the samples where the command hit a rail
  // (the coil then gets less than v_k, and the lag's state follows what the clipped command does).
  int precompensate(std::span<const double> v, std::span<const double> i_hat, std::span<double> command) const;

 private:
  MeasurementChainOptions o_;
  SupplyLimits supply_;
  double h_;                 // sample period, s
  int n_ = 0;                // filter states (0: none, 1 or 2)
  double phi_[2][2] = {};    // state transition over one period
  double g0_[2] = {};        // response to the input at the interval's start
  double g1_[2] = {};        // response to the input's rise over the interval
  int whole_ = 0;            // delay: whole samples
  double frac_ = 0.0;        //        and the fraction of one more
  double lag_a_ = 0.0;       // driver lag: e^{−h/τ_u}
  double lag_c_ = 0.0;       //             the mean over an interval of a unit initial offset, (τ_u/h)(1 − a)
};

}  // namespace r2r
