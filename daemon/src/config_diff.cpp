#include "config_diff.hpp"

#include <cstdio>

#include "r2r/plant/effects.hpp"

namespace r2r::daemon {

bool same_timeline(const Timeline& a, const Timeline& b) {
  return a.t_p == b.t_p && a.T == b.T && a.t_f == b.t_f && a.f_s == b.f_s && a.margin == b.margin &&
         a.margin_ramp == b.margin_ramp;
}
bool same_supply(const SupplyLimits& a, const SupplyLimits& b) { return a.u_min == b.u_min && a.u_max == b.u_max; }
bool same_pull_in(const PullIn& a, const PullIn& b) {
  return a.rated_voltage == b.rated_voltage && a.max_duration == b.max_duration && a.driver_pulse == b.driver_pulse;
}

bool same_sim_plant(const Config& a, const Config& b) {
  const Rho ra = a.device.resolve(), rb = b.device.resolve();
  const SimOptions &pa = a.plant, &pb = b.plant;
  const ContactOptions &ca = pa.contact, &cb = pb.contact;
  const SensorOptions &sa = pa.sensor, &sb = pb.sensor;
  return ra.vector() == rb.vector() && ra.z_min == rb.z_min && ra.z_max == rb.z_max &&
         same_timeline(a.timeline, b.timeline) && same_pull_in(a.pull_in, b.pull_in) &&
         pa.integrator == pb.integrator && pa.substeps == pb.substeps && pa.rtol == pb.rtol &&
         ca.restitution == cb.restitution && ca.sticking_speed == cb.sticking_speed &&
         ca.resolution == cb.resolution && ca.near_gap == cb.near_gap && sa.current_sigma == sb.current_sigma &&
         sa.adc == sb.adc && sa.adc_bits == sb.adc_bits && sa.adc_range == sb.adc_range &&
         sa.resistance_sigma == sb.resistance_sigma && sa.impact_sensor == sb.impact_sensor &&
         pa.noise_seed == pb.noise_seed && pa.device_index == pb.device_index &&
         effects_text(pa) == effects_text(pb) && same_supply(pa.supply, pb.supply) &&  // §11 effects, driver rails
         pa.flux_loop.kp == pb.flux_loop.kp && pa.flux_loop.ki == pb.flux_loop.ki;     // the simulated flux loop
}

std::vector<std::string> restart_only_changes(const Config& a, const DaemonOptions& ao, const Config& b,
                                              const DaemonOptions& bo) {
  std::vector<std::string> out;
  auto check = [&out](bool same, const std::string& what, const std::string& from, const std::string& to) {
    if (!same) out.push_back(what + ": " + from + " -> " + to + " needs a restart");
  };
  check(ao.plant == bo.plant, "daemon.plant", to_string(ao.plant), to_string(bo.plant));
  check(ao.resolved_state_dir() == bo.resolved_state_dir(), "daemon.state_dir", ao.resolved_state_dir(),
        bo.resolved_state_dir());
  check(ao.resolved_control_socket() == bo.resolved_control_socket(), "daemon.control.socket",
        ao.resolved_control_socket(), bo.resolved_control_socket());
  check(ao.control_group == bo.control_group, "daemon.control.group", ao.control_group, bo.control_group);
  auto octal = [](unsigned m) {
    char t[8];
    std::snprintf(t, sizeof t, "%04o", m);
    return std::string(t);
  };
  check(ao.control_mode == bo.control_mode, "daemon.control.mode", octal(ao.control_mode), octal(bo.control_mode));
  check(ao.resolved_driver_socket() == bo.resolved_driver_socket(), "daemon.driver.socket",
        ao.resolved_driver_socket(), bo.resolved_driver_socket());
  check(ao.driver_user == bo.driver_user, "daemon.driver.user", ao.driver_user, bo.driver_user);
  check(ao.driver_group == bo.driver_group, "daemon.driver.group", ao.driver_group, bo.driver_group);
  check(ao.metrics_listen == bo.metrics_listen, "daemon.metrics.listen", ao.metrics_listen.empty() ? "off" : ao.metrics_listen,
        bo.metrics_listen.empty() ? "off" : bo.metrics_listen);
  check(ao.realtime == bo.realtime && ao.realtime_priority == bo.realtime_priority, "daemon.realtime",
        ao.realtime ? "on" : "off", bo.realtime ? "on" : "off");
  check(ao.history_memory == bo.history_memory && ao.history_segment_operations == bo.history_segment_operations &&
            ao.history_keep_segments == bo.history_keep_segments && ao.fsync == bo.fsync,
        "daemon.history / daemon.persist", "old", "new");
  check(a.actuation == b.actuation, "actuation", to_string(a.actuation), to_string(b.actuation));
  check(a.timeline.f_s == b.timeline.f_s, "timeline.f_s", std::to_string(a.timeline.f_s),
        std::to_string(b.timeline.f_s));
  check(a.timeline.samples() == b.timeline.samples(), "timeline (samples per window)",
        std::to_string(a.timeline.samples()), std::to_string(b.timeline.samples()));
  return out;
}

}  // namespace r2r::daemon
