// The validate() methods of the option structs declared in the model, control and plant headers. Each returns
// "" when the struct is usable, else one problem per line as "key: message" with the YAML key name, so the
// config loader can point at the line that set it and code that builds the structs gets the same checks.
#include <cmath>
#include <string>

#include "problems.hpp"
#include "r2r/control/timeline.hpp"
#include "r2r/model/rho.hpp"
#include "r2r/plant/relay_state.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace {

using r2r::config_detail::format_number;
using r2r::config_detail::Problems;

// Relative tolerance on f_s·t_f being a whole number: f_s = 100 kHz, t_f = 8e-3 gives 799.9999999999999.
constexpr double kSampleCountTolerance = 1e-9;
// A window longer than this many samples is a typo (10 s at 1 MHz), not an operation; it would allocate GBs.
constexpr double kMaxSamples = 1e7;
// CVODE's relative tolerance must be tight enough to resolve the contact events; looser is a mistake.
constexpr double kMaxRtol = 1e-3;

}  // namespace

namespace r2r {

std::string Rho::validate() const {
  Problems p;
  const char* units[kDrawn] = {"kg", "N/m", "m", "N*s/m", "1/(H*m)", "1/H", "1/H", "Wb", "Ohm"};
  const auto v = vector();
  for (int j = 0; j < kDrawn; ++j) {
    const auto u = static_cast<std::size_t>(j);
    // Damping may vanish; every other component is a positive physical quantity.
    if (j == 3)
      p.non_negative(names()[u], v[u], units[j]);
    else
      p.positive(names()[u], v[u], units[j]);
  }
  const bool stops_ok = p.non_negative("z_min", z_min, "m") && p.finite("z_max", z_max);
  if (stops_ok && !(z_max > z_min))
    p.add("z_max", "must be > z_min = " + format_number(z_min) + " m, got " + format_number(z_max));
  // At rest the spring must hold the armature against the open stop (§2), i.e. push towards larger z there.
  if (stops_ok && std::isfinite(z_s) && z_s > 0 && !(z_s > z_max))
    p.add("z_s", "must be > z_max = " + format_number(z_max) +
                     " m (the spring must hold the armature open), got " + format_number(z_s));
  return p.str();
}

std::string Timeline::validate() const {
  Problems p;
  bool ok = p.positive("t_p", t_p, "s");
  ok = p.positive("T", T, "s") && ok;
  ok = p.positive("t_f", t_f, "s") && ok;
  ok = p.positive("f_s", f_s, "Hz") && ok;
  p.non_negative("margin", margin, "");
  ok = p.positive("margin_ramp", margin_ramp, "s") && ok;
  if (!ok) return p.str();  // the cross checks below would only repeat a bad field

  if (t_p + T > t_f)
    p.add("t_f", "t_p + T = " + format_number(t_p + T) + " s must not exceed t_f = " + format_number(t_f) + " s");
  else if (t_p + T + margin_ramp > t_f)
    p.add("margin_ramp", "t_p + T + margin_ramp = " + format_number(t_p + T + margin_ramp) +
                             " s must not exceed t_f = " + format_number(t_f) + " s");

  const double n = f_s * t_f;
  if (n < 2.0 - kSampleCountTolerance)
    p.add("t_f", "f_s * t_f = " + format_number(n) + " samples, need at least 2");
  else if (n > kMaxSamples)
    p.add("t_f", "f_s * t_f = " + format_number(n) + " samples, more than the limit of " +
                     format_number(kMaxSamples));
  else if (std::fabs(n - std::round(n)) > kSampleCountTolerance * n)
    p.add("t_f", "f_s * t_f = " + format_number(n) + " must be a whole number of samples");
  return p.str();
}

std::string SupplyLimits::validate() const {
  Problems p;
  const bool lo = p.finite("u_min", u_min);
  const bool hi = p.finite("u_max", u_max);
  if (!(lo && hi)) return p.str();
  // Every profile starts at 0 V (no flux, §5) and the coil needs a positive voltage to close.
  if (u_min > 0) p.add("u_min", "must be <= 0 V (every profile starts at 0 V), got " + format_number(u_min));
  if (!(u_max > 0)) p.add("u_max", "must be > 0 V (the coil needs a positive voltage), got " + format_number(u_max));
  if (!(u_min < u_max))
    p.add("u_max", "must be > u_min = " + format_number(u_min) + " V, got " + format_number(u_max));
  return p.str();
}

std::string PullIn::validate() const {
  Problems p;
  p.positive("rated_voltage", rated_voltage, "V");
  p.positive("max_duration", max_duration, "s");
  p.positive("driver_pulse", driver_pulse, "s");
  return p.str();
}

std::string ContactOptions::validate() const {
  Problems p;
  // e = 1 would bounce forever (a Zeno sequence); e < 0 is not a rebound.
  if (p.finite("restitution", restitution) && !(restitution >= 0 && restitution < 1))
    p.add("restitution", "must be in [0, 1), got " + format_number(restitution));
  // A zero sticking speed with e > 0 never stops bouncing.
  p.positive("sticking_speed", sticking_speed, "m/s");
  p.positive("resolution", resolution, "m");
  p.positive("near_gap", near_gap, "m");
  return p.str();
}

std::string SensorOptions::validate() const {
  Problems p;
  p.non_negative("current_sigma", current_sigma, "A");
  p.in_range("adc_bits", adc_bits, 1, 24);
  p.positive("adc_range", adc_range, "A");
  p.non_negative("resistance_sigma", resistance_sigma, "Ohm");
  return p.str();
}

std::string SimOptions::validate() const {
  Problems p;
  if (integrator != Integrator::fast && integrator != Integrator::cvode)
    p.add("integrator", "unknown integrator " + std::to_string(static_cast<int>(integrator)));
  p.in_range("substeps", substeps, 1, 1000);
  if (p.finite("rtol", rtol) && !(rtol > 0 && rtol <= kMaxRtol))
    p.add("rtol", "must be in (0, " + format_number(kMaxRtol) + "], got " + format_number(rtol));
  p.add_prefixed("contact.", contact.validate());
  p.add_prefixed("sensor.", sensor.validate());
  p.add_prefixed("effects.", effects.validate());
  // Combinations that make no sense.
  if (effects.impact_sensor.active() && !sensor.impact_sensor)
    p.add("effects.impact_sensor", "a noisy impact sensor needs plant.sensor.impact_sensor: true (the capture "
                                   "has no impact reading without one)");
  if (energy_ledger && integrator != Integrator::cvode)
    p.add("integrator", "the energy ledger is integrated by cvode only, got " + std::string(to_string(integrator)));
  return p.str();
}

}  // namespace r2r
