#include "r2r/plant/simulated_relay.hpp"

#include <algorithm>
#include <cmath>

#include "cvode_integrator.hpp"
#include "fast_integrator.hpp"
#include "r2r/model/noise.hpp"

namespace r2r {

const char* to_string(Integrator i) { return i == Integrator::cvode ? "cvode" : "fast"; }

bool parse_integrator(const std::string& s, Integrator* out) {
  if (s == "cvode") return *out = Integrator::cvode, true;
  if (s == "fast") return *out = Integrator::fast, true;
  return false;
}

SimulatedRelay::SimulatedRelay(const Rho& rho, const Timeline& timeline, const PullIn& pull_in,
                               const SimOptions& options)
    : rho_(rho),
      timeline_(timeline),
      pull_in_(pull_in),
      options_(options),
      driver_(options.effects.driver, options.supply),
      sensor_(options.effects.current_sensor, options.sensor, timeline.dt()),
      flux_loop_(options.flux_loop, options.supply, timeline.dt()) {
  const DynamicsOptions& dyn = options.effects.dynamics;
  const Rho first = rho_at(1);
  if (options.integrator == Integrator::cvode)
    integrator_ = std::make_unique<CvodeIntegrator>(first, options.contact, dyn, timeline, options.rtol,
                                                    options.energy_ledger);
  else
    integrator_ = std::make_unique<FastIntegrator>(first, options.contact, dyn, timeline, options.substeps);
  playing_ = first;
}

SimulatedRelay::~SimulatedRelay() = default;

double SimulatedRelay::power_up_resistance() {
  NoiseStream noise(options_.noise_seed, options_.device_index, 0);
  return rho_at(0).R + options_.sensor.resistance_sigma * noise.normal();
}

// One operation as the hardware chain runs it, sample by sample: at t_k the driver turns the command into the
// applied voltage (it sees the current the coil carries when it switches), the coil current i(t_k⁺) is taken
// just after that voltage is applied (§11.1), the sensor reads it, and the dynamics integrate to t_k+1. After
// the window the pull-in guarantee plays the rated voltage through the same driver. kPlain: no driver effect,
// no eddy loop, no sensor chain and no flux loop, where every stage is the identity and the loop is that of the
// plant of §2. With `flux` the flux loop forms the command u_k in front of the driver from λ̂_k, which the
// samples up to i_{k−1} gave (the sample of t_k is taken after u_k is applied), and advances λ̂ with the voltage
// the driver applied over the interval and the reading of t_k.
template <bool kPlain>
void SimulatedRelay::play_with(std::span<const double> u, const FluxReference* flux, NoiseStream& noise,
                               Capture* out) {
  HybridIntegrator& hi = *integrator_;
  const MagneticCircuit& mc = hi.dynamics().circuit;
  const bool eddy = mc.epsilon != 0.0;
  const int n = static_cast<int>(u.size());
  begin_play(static_cast<std::size_t>(n), flux, out);
  const double dt = timeline_.dt();
  double u_end = 0.0;  // the voltage at the end of the previous interval (t_k⁻), V
  for (int k = 0; k < n; ++k) {
    const auto s = static_cast<std::size_t>(k);
    const detail::State& y = hi.state();
    const double i_m = mc.magnetizing_current(y[0], y[2]);
    trace_.z[s] = y[0];
    trace_.v[s] = y[1];
    trace_.lambda[s] = y[2];
    if constexpr (kPlain) {
      trace_.i[s] = i_m;
      trace_.u[s] = u[s];
      out->i[s] = sensor_.digitise(i_m, noise);
      hi.integrate_interval(timeline_.t(k + 1), AppliedVoltage::constant(u[s]), false, &trace_);
    } else {
      const double t_k = timeline_.t(k);
      const double i_before = eddy ? mc.coil_current(y[0], y[2], u_end) : i_m;
      double u_cmd = u[s];
      if (flux != nullptr) {
        trace_.lambda_hat[s] = flux_loop_.lambda_hat();
        u_cmd = flux_loop_.command(u[s], flux->x3_ref[s]);
      }
      const AppliedVoltage a = driver_.apply(u_cmd, i_before, t_k, dt);
      // The capture carries the voltage the coil received over the interval (the driver's gain, drop, lag and
      // rails included): what a flux driver measures at its output, and what the reading and the strategy use.
      if (flux != nullptr) out->u[s] = interval_mean(a, t_k, dt);
      const double u_now = a.at(t_k);
      const double i_after = eddy ? mc.coil_current(y[0], y[2], u_now) : i_m;
      trace_.i[s] = i_after;
      trace_.u[s] = u_now;
      out->i[s] = sensor_.sample(i_before, i_after, noise);
      if (flux != nullptr) flux_loop_.advance(out->u[s], out->i[s]);
      const double t_next = timeline_.t(k + 1);
      hi.integrate_interval(t_next, a, false, &trace_);
      u_end = a.at(t_next);
    }
  }
  trace_.closed_in_window = hi.mode() == Mode::held_closed;
  if (flux != nullptr) out->clipped = flux_loop_.clipped();
  pull_in_and_finish<kPlain>(u_end);
}

// Pull-in guarantee (§5): the rated voltage until held closed, for at most max_duration.
template <bool kPlain>
void SimulatedRelay::pull_in_and_finish(double u_end) {
  HybridIntegrator& hi = *integrator_;
  const MagneticCircuit& mc = hi.dynamics().circuit;
  const bool eddy = mc.epsilon != 0.0;
  const double dt = timeline_.dt();
  const int n = timeline_.samples();
  const double t_f = hi.t();
  if (hi.mode() != Mode::held_closed) {
    for (int k = n; hi.mode() != Mode::held_closed; ++k) {
      const double t_next = timeline_.t(k + 1);
      if (t_next - t_f > pull_in_.max_duration * (1.0 + 1e-12)) break;
      if constexpr (kPlain) {
        hi.integrate_interval(t_next, AppliedVoltage::constant(pull_in_.rated_voltage), true, &trace_);
      } else {
        const detail::State& y = hi.state();
        const double i_before = eddy ? mc.coil_current(y[0], y[2], u_end) : mc.magnetizing_current(y[0], y[2]);
        const AppliedVoltage a = driver_.apply(pull_in_.rated_voltage, i_before, hi.t(), dt);
        hi.integrate_interval(t_next, a, true, &trace_);
        u_end = a.at(hi.t());
      }
    }
  }
  hi.finish(t_f, &trace_);
}

void SimulatedRelay::begin_play(std::size_t samples, const FluxReference* flux, Capture* out) {
  integrator_->start(&trace_, samples);
  out->i.resize(samples);
  driver_.reset();
  sensor_.reset();
  if (flux != nullptr) {
    flux_loop_.reset(flux->R_hat);
    out->u.resize(samples);
    trace_.lambda_hat.resize(samples);
  } else {
    out->u.clear();
    out->clipped = 0;
    trace_.lambda_hat.clear();
  }
}

void SimulatedRelay::play(std::span<const double> u, const FluxReference* flux, NoiseStream& noise, Capture* out) {
  const PlantEffects& e = options_.effects;
  if (flux == nullptr && !e.driver.active() && e.dynamics.eddy_epsilon == 0.0 && !e.current_sensor.active())
    play_with<true>(u, nullptr, noise, out);
  else
    play_with<false>(u, flux, noise, out);
}

PlantFault SimulatedRelay::execute(std::span<const double> u, std::int64_t operation, Capture* out) {
  const int n = timeline_.samples();
  if (static_cast<int>(u.size()) != n)
    return {false, "profile has " + std::to_string(u.size()) + " samples, the timeline " + std::to_string(n)};
  return run(u, nullptr, operation, out);
}

PlantFault SimulatedRelay::execute(const FluxReference& ref, std::int64_t operation, Capture* out) {
  const std::size_t n = static_cast<std::size_t>(timeline_.samples());
  if (ref.u_ff.size() != n || ref.x3_ref.size() != n)
    return {false, "flux reference has " + std::to_string(ref.u_ff.size()) + " feedforward and " +
                       std::to_string(ref.x3_ref.size()) + " flux samples, the timeline " + std::to_string(n)};
  for (double x : ref.x3_ref)
    if (!std::isfinite(x)) return {false, "flux reference contains a non-finite flux linkage"};
  if (!(std::isfinite(ref.R_hat) && ref.R_hat > 0.0))
    return {false, "flux reference: the driver's R_hat must be a positive resistance, got " + std::to_string(ref.R_hat)};
  return run(ref.u_ff, &ref, operation, out);
}

PlantFault SimulatedRelay::run(std::span<const double> u, const FluxReference* flux, std::int64_t operation,
                               Capture* out) {
  if (PlantFault f = prepare(u, operation); !f.ok) return f;
  NoiseStream noise(options_.noise_seed, options_.device_index, static_cast<std::uint64_t>(operation));
  out->operation = operation;
  play(u, flux, noise, out);
  conclude(u, flux, noise, out);
  return {};
}

PlantFault SimulatedRelay::prepare(std::span<const double> u, std::int64_t operation) {
  for (double x : u)
    if (!std::isfinite(x)) return {false, "profile contains a non-finite voltage"};
  // Drift (§11.3): the device this operation plays.
  const DriftOptions& drift = options_.effects.drift;
  if (drift.active()) {
    const Rho now = rho_at(operation);
    if (now.vector() != playing_.vector()) {
      integrator_->set_rho(now);
      playing_ = now;
    }
  }
  return {};
}

void SimulatedRelay::conclude(std::span<const double> u, const FluxReference* flux, NoiseStream& noise,
                              Capture* out) {
  // R̂ = u_hold / i_ss after the hold (§5). Under a constant voltage the coil settles where R i = u whatever the
  // gap, so the settled current is u_applied / R (the driver's steady output for the command u_hold); the
  // sensor averages 64 of its samples, and R̂ is formed with the command, as a real driver would. Under flux
  // actuation the command held at the end is the loop's, and R̂ is formed with the applied voltage.
  const double u_hold = flux != nullptr ? out->u.back() : u.back();
  if (u_hold > 0.0) {
    constexpr int kAverage = 64;
    const double u_applied = driver_.steady(u_hold, u_hold);
    double sum = 0.0;
    for (int j = 0; j < kAverage; ++j) sum += sensor_.steady(u_applied / playing_.R, noise);
    // A flux driver measures its output voltage (λ̂ needs it) and forms R̂ with that measurement.
    const double u_measured = flux != nullptr ? u_applied : u_hold;
    out->R_hat = u_measured > 0.0 ? u_measured / (sum / kAverage) : Capture::kNaN;
  } else {
    out->R_hat = Capture::kNaN;
  }

  const SensorOptions& s = options_.sensor;
  double v_c = Capture::kNaN, v_c_first = Capture::kNaN;
  const ImpactSensorOptions& impact = options_.effects.impact_sensor;
  if (impact.active()) {
    // §11.6: each impact read by the sensor, from the impact stream of this operation.
    NoiseStream heard(options_.noise_seed, options_.device_index, static_cast<std::uint64_t>(out->operation),
                      NoiseStream::kImpactSalt);
    for (std::size_t j = 0; j < trace_.impacts.size(); ++j) {
      const double reading = impact.read(trace_.impacts[j].speed, heard);
      if (j == 0) v_c_first = reading;
      v_c = std::isnan(v_c) ? reading : std::max(v_c, reading);
    }
  } else {
    for (const Impact& im : trace_.impacts) v_c = std::isnan(v_c) ? im.speed : std::max(v_c, im.speed);
    if (!trace_.impacts.empty()) v_c_first = trace_.impacts.front().speed;
  }
  out->impact_measured = s.impact_sensor;
  out->v_c = s.impact_sensor ? v_c : Capture::kNaN;
  out->v_c_first = s.impact_sensor ? v_c_first : Capture::kNaN;
  out->closed_known = true;
  out->closed = trace_.closed_in_window;
  out->pull_in_applied = !trace_.closed_in_window;
  out->failure = !trace_.closed_at_end;
}

}  // namespace r2r
