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
    : rho_(rho), timeline_(timeline), pull_in_(pull_in), options_(options) {
  if (options.integrator == Integrator::cvode)
    integrator_ = std::make_unique<CvodeIntegrator>(rho, options.contact, timeline, pull_in, options.rtol);
  else
    integrator_ = std::make_unique<FastIntegrator>(rho, options.contact, timeline, pull_in, options.substeps);
}

SimulatedRelay::~SimulatedRelay() = default;

namespace {

// The current sensor: white noise, then the ADC (mid-tread quantiser over ±range, saturating).
double sense(double i, const SensorOptions& s, NoiseStream& noise) {
  if (s.current_sigma > 0.0) i += s.current_sigma * noise.normal();
  if (s.adc) {
    const double lsb = 2.0 * s.adc_range / std::ldexp(1.0, s.adc_bits);
    i = std::clamp(std::round(i / lsb) * lsb, -s.adc_range, s.adc_range - lsb);
  }
  return i;
}

}  // namespace

double SimulatedRelay::power_up_resistance() {
  NoiseStream noise(options_.noise_seed, options_.device_index, 0);
  return rho_.R + options_.sensor.resistance_sigma * noise.normal();
}

PlantFault SimulatedRelay::execute(std::span<const double> u, std::int64_t operation, Capture* out) {
  const int n = timeline_.samples();
  if (static_cast<int>(u.size()) != n)
    return {false, "profile has " + std::to_string(u.size()) + " samples, the timeline " + std::to_string(n)};
  for (double x : u)
    if (!std::isfinite(x)) return {false, "profile contains a non-finite voltage"};
  integrator_->run(u, &trace_);

  NoiseStream noise(options_.noise_seed, options_.device_index, static_cast<std::uint64_t>(operation));
  const SensorOptions& s = options_.sensor;
  out->operation = operation;
  out->i.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) out->i[static_cast<std::size_t>(k)] = sense(trace_.i[static_cast<std::size_t>(k)], s, noise);

  // R̂ = u_hold / i_ss after the hold (§5). Under a constant voltage the coil settles where R i = u whatever the
  // gap, so the settled current is u_hold / R; the sensor averages 64 of its samples.
  const double u_hold = u.back();
  if (u_hold > 0.0) {
    constexpr int kAverage = 64;
    double sum = 0.0;
    for (int j = 0; j < kAverage; ++j) sum += sense(u_hold / rho_.R, s, noise);
    out->R_hat = u_hold / (sum / kAverage);
  } else {
    out->R_hat = Capture::kNaN;
  }

  double v_c = Capture::kNaN;
  for (const Impact& im : trace_.impacts) v_c = std::isnan(v_c) ? im.speed : std::max(v_c, im.speed);
  out->impact_measured = s.impact_sensor;
  out->v_c = s.impact_sensor ? v_c : Capture::kNaN;
  out->v_c_first = s.impact_sensor && !trace_.impacts.empty() ? trace_.impacts.front().speed : Capture::kNaN;
  out->closed_known = true;
  out->closed = trace_.closed_in_window;
  out->pull_in_applied = !trace_.closed_in_window;
  out->failure = !trace_.closed_at_end;
  return {};
}

}  // namespace r2r
