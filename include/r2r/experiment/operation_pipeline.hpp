// What one operation does after its capture, in one place for both front ends (docs/architecture.md): r2rd
// (threads, deadlines, persistence around it) and r2r-sim (lanes, chunks, outputs around it). OperationCycle
// plans an operation before the plant plays it; this pipeline takes over when the capture is back:
//   1. read the armature at t_f, as a driver without a position sensor can: the driver's own report, else the
//      closed detector: with PipelineOptions::identified_reading (r2rd) through the reading model identified
//      from the held-open samples of the earlier operations, and "not known" until that model is trusted;
//      without it (the Monte Carlo's records as they were) through the θ̂ the profile was computed from;
//   2. build the observation the strategy is told and hand it to the host, which tells it at once (r2r-sim) or
//      starts the strategy's turn on another thread (r2rd);
//   3. check the capture's R̂ against the power-up measurement: the R̂ (θ7) the next operation is planned with
//      (§5; with a measurement chain in the model, the coil's: through the chain's known stages); and against what the capture itself shows of R (capture_resistance.hpp), which a driver's R̂ taken
//      on an unsettled current contradicts (disputed: said, not acted on); the host then plans the next
//      operation (r2rd's deadline rule runs there);
//   4. the operation's costs and metrics (§6): from the simulator's ground truth when there is one, else from
//      what the capture carries;
//   5. the model-adequacy monitor's update (§11), for operations whose profile the strategy planned, and the
//      consistency verdict (adequacy.consistency: the played θ̂ against the reading model);
//   6. the record's verdicts: the reading against the ground truth (false closed, missed), the adequacy flag;
//   7. the chain's identification from the current alone (identify/sensor_offset.hpp): the sensor's offset from
//      the samples before any current flowed, with its uncertainty, against the configured chain's (where they
//      contradict it, the coil's models of the next operations remove the identified offset);
//   8. (identified_reading, or the consistency verdict) the reading model's refit with this operation's
//      held-open samples, for the next reading: off the capture → profile path (it costs about a millisecond).
//      Until the model is known, the refit runs before stage 1 instead, so that the first operation is read too.
// The stages run in this order because each front end needs the observation as early as possible (the
// strategy's turn runs while the rest is computed) and the next plan before the metrics (which it does not use).
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "r2r/adapt/adequacy.hpp"
#include "r2r/adapt/consistency.hpp"
#include "r2r/adapt/observation.hpp"
#include "r2r/control/closed_detector.hpp"
#include "r2r/control/measurement_chain.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/identify/reading_model.hpp"
#include "r2r/identify/sensor_offset.hpp"
#include "r2r/plant/relay_state.hpp"

namespace r2r {

struct PipelineOptions {
  Timeline timeline;
  ContactOptions contact;       // the simulator's contact rules (its metrics)
  AdequacyOptions adequacy;     // the model-adequacy monitor
  double R_hat_factor = 2.0;    // a capture's R̂ outside [R̂₀/f, R̂₀·f] (R̂₀: power-up) is implausible, > 1
  // A capture's R̂ that differs from the capture's own estimate R_c (capture_resistance.hpp) by more than this
  // share of R_c, plus that estimate's uncertainty from the sensor noise it saw, is disputed, 1 (0: not checked).
  double R_hat_tolerance = 0.05;
  // Read the armature through the identified reading model (never the strategy's θ̂), "not known" until it is
  // trusted: r2rd, whose safety alarm counts the known readings. Off, every reading is through the profile's θ̂
  // (the Monte Carlo's records as they were).
  bool identified_reading = false;
  Theta nominal;                // θ_nom of the device geometry: where the reading model starts
  // Label a raised condition's residual "theta" when the model's own directions ∂ŷ2/∂θ̂ explain it (a strategy
  // that has not converged): r2rd, which reports the structure. Each costs a sensitivity of the profile; the
  // Monte Carlo, which keeps only the flag, leaves it off.
  bool theta_directions = false;
  // The measurement chain in the model (the plan's, OperationCycle): its sensor stages enter the directions.
  MeasurementChainOptions chain;
  // The consistency verdict (adequacy.consistency, consistency.hpp) compares these adapted components of the
  // played θ̂ with the reading model; never for a θ̂ that is no model of the current (R2R-DM's: false).
  std::vector<int> adapted;
  bool theta_models_current = true;
};

// One captured operation as a front end hands it over. The spans of the observation point into `planned` and
// `capture`, which the caller keeps alive until process() returns.
struct CapturedOperation {
  const PlannedOperation* planned = nullptr;  // what was played
  const Capture* capture = nullptr;           // what came back
  bool profile_known = true;  // false: a driver's replayed capture whose profile matches none known
  bool predicted = true;      // the profile carries a prediction ŷ2 (not the safe profile): J is defined
  bool judged = true;         // the strategy planned it: the adequacy monitor observes it
  const SimTrace* truth = nullptr;  // the simulator's ground truth (null for a driver)
  const Rho* truth_rho = nullptr;   // the device that trace is of (with `truth`)
};

// What the pipeline found, stage by stage (valid until the next process()).
struct OperationOutcome {
  std::int64_t operation = 0;
  ClosedDetection closed;       // 1: what was read of the armature (never the simulator's state)
  bool read_identified = false; //    through the identified reading model (else a report, the profile's θ̂ or
                                //    not known)
  Observation observation;      // 2: what the strategy is told
  double R_hat = 0.0;           // 3: the R̂ the next operation uses, Ω
  bool R_hat_changed = false;   //    the capture's R̂ replaced the previous one (and differs from it)
  bool R_hat_rejected = false;  //    the capture's R̂ was implausible: the previous one is kept
  std::string R_hat_problem;    //    why, when rejected
  double R_hat_capture = std::numeric_limits<double>::quiet_NaN();  // what the capture shows of R, Ω (NaN: it
                                //    cannot tell: no held tail, a moving armature, a flux loop's voltage)
  bool R_hat_disputed = false;  //    the capture's R̂ and R_hat_capture disagree beyond R_hat_tolerance
  std::string R_hat_dispute;    //    how, when disputed
  OperationMetrics metrics;     // 4: NaN J for a profile without prediction
  bool judged = false;          // 5: the adequacy monitor observed this operation
  // 6: with a ground truth: held closed at t_f by the simulator's gap over the detector's tail samples (the
  //    detector's own criterion), and the record flags of the Monte Carlo (record_flag::).
  bool truth_closed = false;
  std::uint8_t flags = 0;
  // 7: the sensor's offset as the captures so far show it, A, and its 1σ (NaN: not known yet), and how the
  //    configured chain's offset contradicts it ("" when it does not).
  double sensor_offset = std::numeric_limits<double>::quiet_NaN();
  double sensor_offset_uncertainty = std::numeric_limits<double>::quiet_NaN();
  std::string chain_contradiction;
};

// The front end's part of the sequence.
class PipelineHost {
 public:
  // Stage 2: the strategy's observation of this operation (told now, or handed to another thread).
  virtual void tell(const OperationOutcome& outcome) = 0;
  // Stage 3 done: outcome.R_hat is the next operation's θ7 and nothing the next plan needs is missing.
  virtual void plan_next(const OperationOutcome& outcome) { (void)outcome; }

 protected:
  ~PipelineHost() = default;
};

class OperationPipeline {
 public:
  // `R_hat`: the R̂ in effect (the next plan's θ7); `power_up_R_hat`: the centre of the plausible range of a
  // capture's R̂ (NaN: not known yet, every positive finite R̂ is plausible).
  OperationPipeline(const PipelineOptions& options, double R_hat, double power_up_R_hat);

  // Runs the stages on `op`, calling `host` at stages 2 and 3.
  const OperationOutcome& process(const CapturedOperation& op, PipelineHost& host);

  double R_hat() const { return R_hat_; }
  double power_up_R_hat() const { return power_up_R_hat_; }
  void set_R_hat(double R_hat) { R_hat_ = R_hat; }
  void set_power_up_R_hat(double R_hat) { power_up_R_hat_ = R_hat; }
  // A new strategy or config converges anew: the adequacy monitor starts over with `options`.
  void reset_adequacy(const AdequacyOptions& options);
  const AdequacyMonitor& adequacy() const { return adequacy_; }
  const ConsistencyMonitor& consistency() const { return consistency_; }
  // The consistency verdict runs (adequacy.consistency on, a θ̂ that models the current).
  bool consistency_enabled() const { return options_.adequacy.consistency && options_.theta_models_current; }
  const PipelineOptions& options() const { return options_; }
  // The plausibility factor (daemon.safety.R_hat_factor), which a reload may change.
  void set_R_hat_factor(double f) { options_.R_hat_factor = f; }
  // The measurement chain the plans now use (a driver's hello, a reload).
  void set_chain(const MeasurementChainOptions& chain);
  const OperationOutcome& last() const { return out_; }
  const ReadingModel& reading_model() const { return reading_; }
  const SensorOffsetEstimate& sensor_offset() const { return offset_; }

 private:
  ClosedDetection read_armature(const CapturedOperation& op);
  void identify_reading(const CapturedOperation& op);
  void check_R_hat(const CapturedOperation& op);
  double coil_R_hat(const CapturedOperation& op) const;  // the capture's R̂ through the chain's stages
  const CapturedOperation& coil_view(const CapturedOperation& op);  // the capture as the coil saw it
  void cross_check_R_hat(const CapturedOperation& op);
  void measure(const CapturedOperation& op);
  void judge(const CapturedOperation& op);
  void verdicts(const CapturedOperation& op);
  void identify_chain(const CapturedOperation& op);

  PipelineOptions options_;
  double R_hat_;
  double power_up_R_hat_;
  AdequacyMonitor adequacy_;
  ConsistencyMonitor consistency_;
  std::int64_t judged_ = 0;     // operations the adequacy monitor observed (the consistency verdict's warm-up)
  ReadingModel reading_;
  SensorOffsetEstimate offset_;
  Capture coil_capture_;        // coil_view(): the capture through the chain's inverse (with a chain only)
  CapturedOperation coil_op_;
  std::optional<MetricsReference> reference_;  // of the last truth's stops (recomputed when they change)
  double reference_z_min_ = 0.0, reference_z_max_ = 0.0;
  OperationOutcome out_;
};

}  // namespace r2r
