#include "r2r/experiment/operation_pipeline.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "r2r/adapt/cost.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/experiment/capture_resistance.hpp"
#include "r2r/experiment/device_record.hpp"

namespace r2r {

namespace {

int preflux_samples(const Timeline& tl) { return static_cast<int>(std::lround(tl.t_p * tl.f_s)); }

// The voltage the coil was given: the flux loop's (Capture::u) under flux actuation, else the flat model's
// voltage the command was pre-compensated for, else the profile.
std::span<const double> applied_voltage(const PlannedOperation& planned, const Capture& capture) {
  return coil_voltage(planned, capture);
}

// ∂ŷ2/∂θ̂_j at θ̂ for every θ of the model, column-major: what a change of θ̂ can do to the prediction (θ7 does
// not enter ŷ2; θ10 only under the extended model, where its column is the flux rate). Empty when not computable.
// With a sensor chain in the model, through its linear part (a change of î seen by the sensor).
std::vector<double> model_directions(const Timeline& tl, const Theta& theta, const MeasurementChainOptions& chain) {
  Eigen::MatrixXd s;
  if (!FlatController(tl, SupplyLimits{}).sensitivity(theta, &s).ok()) return {};
  const MeasurementChain sensor(chain, tl, SupplyLimits{});
  std::vector<double> out;
  for (int j = 1; j <= Theta::kSize; ++j) {
    if (j == 7 || (j == Theta::kEddy && theta(Theta::kEddy) == 0.0)) continue;
    const auto column = s.col(j - 1);
    const std::size_t at = out.size();
    out.insert(out.end(), column.data(), column.data() + column.size());
    sensor.sense(std::span<double>(out).subspan(at), false);
  }
  return out;
}

// The armature's gap as a fraction of its stroke, averaged over the closed detector's tail samples.
double tail_gap(const std::vector<double>& z, const Rho& rho) {
  const auto tail = std::min<std::size_t>(z.size(), static_cast<std::size_t>(ClosedDetectorOptions{}.tail));
  double sum = 0.0;
  for (std::size_t k = z.size() - tail; k < z.size(); ++k) sum += (z[k] - rho.z_min) / (rho.z_max - rho.z_min);
  return tail > 0 ? sum / static_cast<double>(tail) : std::nan("");
}

// A driver's operation: only what the capture carries.
OperationMetrics capture_metrics(const Profile& profile, const Capture& c, double f_s) {
  OperationMetrics m;
  m.J = cost_im(c.i.data(), profile.y2_hat.data(), c.i.size(), f_s);
  m.v_c = c.impact_measured ? c.v_c : OperationMetrics::kNaN;
  m.v_c_first = c.impact_measured ? c.v_c_first : OperationMetrics::kNaN;
  m.closed_in_window = c.closed_known && c.closed;
  m.failure = c.failure;
  m.clipped_samples = c.u.empty() ? profile.clipped : c.clipped;  // flux actuation: the driver loop's rails
  m.R_hat = c.R_hat;
  return m;
}

// The coil's R̂ from a driver's (u_hold / i_read, formed with its command and its sensor's reading) through the
// chain's stages with the sensor offset `offset` (coil_R_hat): u_coil / ((u_hold/R̂ − offset)/g_s); R̂ itself
// without a chain or an offset (bit for bit).
double coil_resistance(const CapturedOperation& op, const MeasurementChainOptions& c, double offset) {
  const double R = op.capture->R_hat;
  if ((!c.active() && offset == 0.0) || !op.profile_known || !(std::isfinite(R) && R > 0.0)) return R;
  const std::span<const double> coil = applied_voltage(*op.planned, *op.capture);
  const std::span<const double> command =
      op.capture->u.empty() ? std::span<const double>(op.planned->profile.u) : std::span<const double>(op.capture->u);
  if (coil.empty() || command.empty()) return R;
  const double i_read = command.back() / R;
  const double i = (i_read - offset) / c.current_sensor.gain;
  return i > 0.0 ? coil.back() / i : R;
}

}  // namespace

OperationPipeline::OperationPipeline(const PipelineOptions& options, double R_hat, double power_up_R_hat)
    : options_(options),
      R_hat_(R_hat),
      power_up_R_hat_(power_up_R_hat),
      adequacy_(options.adequacy, options.timeline.f_s, preflux_samples(options.timeline)),
      consistency_(options.adequacy, options.adapted),
      reading_(options.nominal) {
  set_chain(options.chain);
}

// A known delay keeps its whole samples at the reading of no current too.
void OperationPipeline::set_chain(const MeasurementChainOptions& chain) {
  options_.chain = chain;
  SensorOffsetOptions o;
  o.zero_samples = 1 + static_cast<int>(std::floor(chain.current_sensor.delay));
  offset_ = SensorOffsetEstimate(o);
}

void OperationPipeline::reset_adequacy(const AdequacyOptions& options) {
  options_.adequacy = options;
  adequacy_ = AdequacyMonitor(options, options_.timeline.f_s, preflux_samples(options_.timeline));
  consistency_ = ConsistencyMonitor(options, options_.adapted);
  judged_ = 0;
}

const OperationOutcome& OperationPipeline::process(const CapturedOperation& op, PipelineHost& host) {
  const PlannedOperation& planned = *op.planned;
  const Capture& capture = *op.capture;
  out_.operation = planned.operation;
  // Until the reading model is known, this operation's own held-open samples identify it before the reading
  // (the first operation is read too, at the cost of one refit on the capture → profile path, once); later
  // readings use the model of the operations before (stage 7, off that path).
  // What models the coil (the armature reading, its model, the R̂ cross-check) sees the coil's current and R̂.
  const CapturedOperation& coil = coil_view(op);
  const bool identify_now = options_.identified_reading && op.profile_known && !reading_.known();
  if (identify_now) identify_reading(coil);
  out_.closed = read_armature(coil);
  out_.observation = observation_of(planned, capture, out_.closed, options_.timeline.f_s);
  // The sensed current with its sensed prediction (J compares what the sensor reads), and the coil's R̂ through
  // the configured chain: the resistance a strategy that models the current gives its model's coil, which reads
  // through the configured sensor (θ7 of the plans is the same R̂).
  out_.observation.R_hat = coil_R_hat(op);
  host.tell(out_);
  check_R_hat(op);
  cross_check_R_hat(coil);
  host.plan_next(out_);
  measure(op);
  judge(op);
  verdicts(op);
  identify_chain(op);
  // The next reading's model, from this operation's held-open samples (also the consistency verdict's: under
  // `reading: profile` the refit runs for it alone).
  if ((options_.identified_reading || consistency_enabled()) && op.profile_known && !identify_now)
    identify_reading(coil);
  return out_;
}

// The reading model's refit with the voltage the coil was given and the capture's current.
void OperationPipeline::identify_reading(const CapturedOperation& op) {
  reading_.identify(applied_voltage(*op.planned, *op.capture), op.capture->i, op.capture->R_hat,
                    options_.timeline.f_s);
}

// What r2rd knows of the armature at t_f (§11 "What a real driver can know"): a driver's own measurement when it
// reports one (an end switch, an auxiliary contact), else the closed detector on the voltage and current. Never
// the simulator's state: that stays in the record as the ground truth.
ClosedDetection OperationPipeline::read_armature(const CapturedOperation& op) {
  out_.read_identified = false;
  if (op.truth == nullptr && op.capture->closed_known) {
    ClosedDetection reported;
    reported.known = true;
    reported.closed = op.capture->closed;
    return reported;
  }
  // A replayed capture whose profile was not identified: neither the voltage nor the θ̂ is known.
  if (!op.profile_known) return {};
  const Capture& c = *op.capture;
  if (!options_.identified_reading) return read_closed(*op.planned, c, options_.timeline.f_s);
  // The identified model, never the strategy's θ̂: a strategy may hold a θ̂ that is no model of the current
  // (R2R-DM's is chosen for v_c), and the safety alarm counts these readings. Until the model is trusted (the
  // first operation, a fit the held-open current contradicts) the armature is not known, never "not closed".
  // Where its uncertainty could change the verdict, too (ReadingModel::read).
  ClosedDetection d = reading_.read(applied_voltage(*op.planned, c), c.i, c.R_hat, options_.timeline.f_s);
  out_.read_identified = d.known;
  return d;
}

// §5: the next operation uses this operation's R̂. A failed measurement (NaN) keeps the previous one, and so does
// an implausible one, which the host reports as a plant error: a resistance off by orders of magnitude would
// otherwise clip the whole next profile at the supply limit, or become θ7 as it is.
//
// A driver forms R̂ = u_hold / i_read from its command and its sensor's reading (docs/driver-protocol.md). With a
// chain in the model that is not the coil's: the coil got the voltage the command was pre-compensated for (the
// last sample's u_coil), and the sensor read g_s i + offset. So R̂ is taken as u_coil / ((u_hold/R̂ − offset)/g_s),
// the resistance the model's θ7 means; without a chain, as it is (bit for bit).
double OperationPipeline::coil_R_hat(const CapturedOperation& op) const {
  return coil_resistance(op, options_.chain, options_.chain.current_sensor.offset);
}

// With a sensor chain in the model, the capture as the coil saw it: the reading's static stages undone (offset
// removed, gain divided; the filter and the delay, which move the settled tail and the slow pre-flux little, are
// not) and R̂ the coil's (coil_R_hat), so that the closed detector's λ̂ = ∫ (u − R̂ i) dt, the reading model and
// the R̂ cross-check, which model the coil, see a consistent u, i and R̂. The offset removed is the configured
// one, unless the captures so far contradict it (stage 7): then the identified one, so that an offset nobody
// described does not scale λ̂ (undescribed, 2 mA read θ5 2.5×, θ6 1.3×, θ8 0.73 of the device's;
// docs/results/identification.md). The R̂ the next operation is planned with stays the configured chain's.
// Without a chain and without a contradicted offset: `op` itself.
const CapturedOperation& OperationPipeline::coil_view(const CapturedOperation& op) {
  const ChainSensorOptions& s = options_.chain.current_sensor;
  const double offset = offset_.contradiction(s.offset).empty() ? s.offset : offset_.offset();
  if ((!options_.chain.active() && offset == 0.0) || !op.profile_known) return op;
  coil_capture_ = *op.capture;
  if (s.gain != 1.0 || offset != 0.0)
    for (double& x : coil_capture_.i) x = (x - offset) / s.gain;
  coil_capture_.R_hat = coil_resistance(op, options_.chain, offset);
  coil_op_ = op;
  coil_op_.capture = &coil_capture_;
  return coil_op_;
}

void OperationPipeline::check_R_hat(const CapturedOperation& op) {
  out_.R_hat_changed = out_.R_hat_rejected = false;
  out_.R_hat_problem.clear();
  const double R = coil_R_hat(op);
  if (!std::isnan(R)) {
    const double f = options_.R_hat_factor;
    char m[240];
    if (!(std::isfinite(R) && R > 0.0)) {
      std::snprintf(m, sizeof m, "R_hat %g ohm is not a resistance", R);
      out_.R_hat_rejected = true;
    } else if (std::isfinite(power_up_R_hat_) && !(R >= power_up_R_hat_ / f && R <= power_up_R_hat_ * f)) {
      std::snprintf(m, sizeof m,
                    "R_hat %.6g ohm is outside the plausible %.6g .. %.6g ohm (daemon.safety.R_hat_factor %g around "
                    "the power-up %.6g ohm): the previous %.6g ohm is kept",
                    R, power_up_R_hat_ / f, power_up_R_hat_ * f, f, power_up_R_hat_, R_hat_);
      out_.R_hat_rejected = true;
    } else {
      out_.R_hat_changed = R != R_hat_;
      R_hat_ = R;
    }
    if (out_.R_hat_rejected) out_.R_hat_problem = m;
  }
  out_.R_hat = R_hat_;
}

// R̂ is not taken on trust (docs/driver-protocol.md): the capture's tail, where the voltage is held, shows what the
// current settles to. A driver's R̂ that disagrees is disputed (counted and reported by the host) but still used,
// as the plausibility rule allows: the capture's own estimate is a check, not a measurement of the settled coil.
// Before the host's plan_next (which counts it): a few hundred flops over the window's tail.
void OperationPipeline::cross_check_R_hat(const CapturedOperation& op) {
  out_.R_hat_capture = std::numeric_limits<double>::quiet_NaN();
  out_.R_hat_disputed = false;
  out_.R_hat_dispute.clear();
  const double R = op.capture->R_hat;
  if (!(options_.R_hat_tolerance > 0.0) || !op.profile_known || out_.R_hat_rejected || !(std::isfinite(R) && R > 0.0))
    return;
  // Only an armature read closed is at rest with a constant inductance: then the hold's current is a first-order
  // decay. An open one may be moving (its motion's EMF is in the current), and the tail tells nothing certain.
  const CaptureResistance c =
      capture_resistance(applied_voltage(*op.planned, *op.capture), op.capture->i, options_.timeline.f_s);
  if (!(out_.closed.known && out_.closed.closed)) return;
  if (!c.known) return;
  out_.R_hat_capture = c.R;
  const double allowed = options_.R_hat_tolerance + c.uncertainty;
  if (std::fabs(R - c.R) <= allowed * c.R) return;
  out_.R_hat_disputed = true;
  char m[320];
  std::snprintf(m, sizeof m,
                "R_hat %.6g ohm is %+.1f %% off what the capture shows (u_hold / i_inf = %.6g ohm, the current %s at "
                "the end of the window; allowed %.1f %%): was it measured on a settled current?",
                R, 100.0 * (R / c.R - 1.0), c.R, c.settled ? "settled" : "extrapolated from its decay",
                100.0 * allowed);
  out_.R_hat_dispute = m;
}

void OperationPipeline::measure(const CapturedOperation& op) {
  const PlannedOperation& planned = *op.planned;
  if (op.truth != nullptr) {
    const Rho& rho = *op.truth_rho;
    if (!reference_ || reference_z_min_ != rho.z_min || reference_z_max_ != rho.z_max) {
      reference_.emplace(options_.timeline, rho.z_min, rho.z_max, options_.contact.near_gap);
      reference_z_min_ = rho.z_min, reference_z_max_ = rho.z_max;
    }
    out_.metrics = compute_metrics(*reference_, planned.profile, *op.capture, *op.truth);
  } else {
    out_.metrics = capture_metrics(planned.profile, *op.capture, options_.timeline.f_s);
  }
  if (!op.predicted) out_.metrics.J = OperationMetrics::kNaN;
}

// Only operations the strategy planned say anything about its model: late, paused and safe profiles are not
// judged (a NaN J never counts anyway).
void OperationPipeline::judge(const CapturedOperation& op) {
  out_.judged = op.judged && op.predicted;
  if (!out_.judged) return;
  const PlannedOperation& planned = *op.planned;
  const Timeline& tl = options_.timeline;
  ModelDirections directions;
  if (options_.theta_directions)
    directions = [this, &tl, &planned] { return model_directions(tl, planned.used, options_.chain); };
  adequacy_.observe(planned.operation, out_.metrics.J, op.capture->i, planned.profile.y2_hat,
                    applied_voltage(planned, *op.capture), planned.used(7), planned.used(Theta::kEddy), directions);
  ++judged_;
  if (!consistency_enabled() || !reading_.known()) return;
  // The played θ̂ against the held-open model of the operations before this one.
  const Theta& held = reading_.theta();
  const std::array<double, 3> h = reading_.spread();
  const HeldOpenModel model{{held(5), held(6), held(8), reading_.theta10()},
                            {h[0], h[1], h[2], reading_.theta10_spread()}};
  consistency_.observe(planned.operation, planned.used, model, reading_.trusted(), adequacy_.state(), judged_);
}

// What the current alone shows of the chain: the offset from the samples before any current flowed (a capture
// whose profile is not known has no known first voltage, and says nothing).
void OperationPipeline::identify_chain(const CapturedOperation& op) {
  if (op.profile_known && !op.capture->i.empty()) {
    const std::span<const double> u = applied_voltage(*op.planned, *op.capture);
    if (!u.empty()) offset_.observe(op.capture->i, u[0]);
  }
  out_.sensor_offset = offset_.known() ? offset_.offset() : std::numeric_limits<double>::quiet_NaN();
  out_.sensor_offset_uncertainty = offset_.uncertainty();
  out_.chain_contradiction = offset_.contradiction(options_.chain.current_sensor.offset);
}

void OperationPipeline::verdicts(const CapturedOperation& op) {
  const OperationMetrics& m = out_.metrics;
  std::uint8_t flags = 0;
  if (m.closed_in_window) flags |= record_flag::kClosedInWindow;
  if (m.failure) flags |= record_flag::kFailure;
  if (op.planned->fallback) flags |= record_flag::kFallback;
  if (m.clipped_samples > 0) flags |= record_flag::kClipped;
  // The reading against the simulator's gap over the same tail samples (a fraction of the stroke).
  out_.truth_closed = op.truth != nullptr &&
                      tail_gap(op.truth->z, *op.truth_rho) < ClosedDetectorOptions{}.closed_fraction;
  const ClosedDetection& read = out_.closed;
  if (op.truth != nullptr) {
    if (!read.known) flags |= record_flag::kClosedUnread;
    if (read.known && read.closed && !out_.truth_closed) flags |= record_flag::kFalseClosed;
    if (read.known && !read.closed && out_.truth_closed) flags |= record_flag::kMissedClosed;
  }
  if (adequacy_.state().inadequate) flags |= record_flag::kModelInadequate;
  out_.flags = flags;
}

}  // namespace r2r
