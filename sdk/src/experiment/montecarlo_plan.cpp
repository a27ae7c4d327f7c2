#include "r2r/experiment/montecarlo_plan.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>

#include "r2r/plant/effects.hpp"

namespace r2r {

namespace {

// Round-trip text of a double, so that two runs differing in any bit of any number differ in the description.
std::string exact(double x) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
  return ec == std::errc() ? std::string(buf, ptr) : std::string("?");
}

}  // namespace

std::string parse_shard(const std::string& text, Shard* out) {
  const auto slash = text.find('/');
  const std::string bad = "--shard: '" + text + "' is not k/n with 0 <= k < n (e.g. 3/8)";
  if (slash == std::string::npos) return bad;
  Shard s;
  const char* b = text.data();
  const auto r1 = std::from_chars(b, b + slash, s.index);
  const auto r2 = std::from_chars(b + slash + 1, b + text.size(), s.count);
  if (r1.ec != std::errc() || r1.ptr != b + slash || r2.ec != std::errc() || r2.ptr != b + text.size() ||
      slash == 0 || s.count == 0 || s.index >= s.count)
    return bad;
  *out = s;
  return {};
}

std::uint64_t chunk_count(const MonteCarloSettings& settings) {
  return (settings.devices + settings.chunk_devices - 1) / settings.chunk_devices;
}

std::vector<std::uint64_t> chunk_devices(const MonteCarloSettings& settings, std::uint64_t chunk, const Shard& shard) {
  std::vector<std::uint64_t> devices;
  const std::uint64_t first = chunk * settings.chunk_devices;
  const std::uint64_t end = std::min(settings.devices, first + settings.chunk_devices);
  for (std::uint64_t i = first; i < end; ++i)
    if (shard.contains(i)) devices.push_back(i);
  return devices;
}

std::string run_description(const Config& c, const MonteCarloSettings& s, const ExperimentStrategy& strategy,
                            const std::string& plugin_version, const RecordLayout& layout) {
  const Rho geometry = c.device.resolve();
  const Timeline& t = c.timeline;
  const SimOptions& p = c.plant;
  std::string d = "r2r montecarlo records v1\n";
  d += "timeline " + exact(t.t_p) + " " + exact(t.T) + " " + exact(t.t_f) + " " + exact(t.f_s) + " " +
       exact(t.margin) + " " + exact(t.margin_ramp) + "\n";
  d += std::string("mapping ") + to_string(c.mapping) + "\n";
  if (c.model.eddy)  // the extended model (§11); absent, the description is the one of the §3 model
    d += "model eddy " + exact(c.model.theta10_nominal) + " " + exact(c.model.theta10_scale) + " " +
         exact(c.model.theta10_lower) + " " + exact(c.model.theta10_upper) + " " + exact(c.model.theta10_step) + "\n";
  // The measurement chain in the model (only when there is one, for the same reason), every value exact.
  if (c.chain.active()) {
    const ChainSensorOptions& cs = c.chain.current_sensor;
    const ChainDriverOptions& cd = c.chain.driver;
    d += "model chain " + exact(cs.gain) + " " + exact(cs.offset) + " " + exact(cs.cutoff) + " " +
         std::to_string(cs.order) + " " + exact(cs.q) + " " + exact(cs.delay) + " " + exact(cd.gain) + " " +
         exact(cd.drop) + " " + exact(cd.lag) + "\n";
  }
  d += "stops " + exact(geometry.z_min) + " " + exact(geometry.z_max) + "\n";
  d += "supply " + exact(c.supply.u_min) + " " + exact(c.supply.u_max) + "\n";
  d += "pull_in " + exact(c.pull_in.rated_voltage) + " " + exact(c.pull_in.max_duration) + "\n";
  d += std::string("plant ") + to_string(p.integrator) + " " + std::to_string(p.substeps) + " " + exact(p.rtol) + "\n";
  d += "contact " + exact(p.contact.restitution) + " " + exact(p.contact.sticking_speed) + " " +
       exact(p.contact.resolution) + " " + exact(p.contact.near_gap) + "\n";
  d += "sensor " + exact(p.sensor.current_sigma) + " " + (p.sensor.adc ? "adc " : "no-adc ") +
       std::to_string(p.sensor.adc_bits) + " " + exact(p.sensor.adc_range) + " " + exact(p.sensor.resistance_sigma) +
       (p.sensor.impact_sensor ? " impact" : " no-impact") + "\n";
  // The effects of §11 (only when there are any, so that the records of the plant of §2 keep their fingerprint;
  // noise, ADC and restitution are on the lines above).
  if (p.effects.any()) d += "effects " + effects_text(p) + "\n";
  // Flux actuation and its loop (only then, for the same reason).
  if (c.actuation == Actuation::flux)
    d += "actuation flux " + exact(p.flux_loop.kp) + " " + exact(p.flux_loop.ki) + "\n";
  const StrategySpec& sp = strategy.spec;
  d += "strategy " + strategy.label + " " + sp.id + " " + plugin_version + "\n";
  d += "options " + std::to_string(sp.options_yaml.size()) + " " + sp.options_yaml + "\n";
  d += "bounds " + exact(sp.bound_lower) + " " + exact(sp.bound_upper) + " step " + exact(sp.initial_step) + "\n";
  d += "adapted";
  for (int j : layout.adapted) d += " " + std::to_string(j);
  d += "\nlayout " + std::to_string(layout.operations) + " " + std::to_string(layout.samples) + " " +
       std::to_string(layout.fields()) + "\n";
  d += "run seed " + std::to_string(s.seed) + " devices " + std::to_string(s.devices) + " operations " +
       std::to_string(s.operations) + " chunk " + std::to_string(s.chunk_devices) + "\n";
  return d;
}

std::uint64_t run_fingerprint(const Config& config, const MonteCarloSettings& settings,
                              const ExperimentStrategy& strategy, const std::string& plugin_version,
                              const RecordLayout& layout) {
  const std::string d = run_description(config, settings, strategy, plugin_version, layout);
  return fnv1a64(d.data(), d.size());
}

std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t hash) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t k = 0; k < size; ++k) {
    hash ^= p[k];
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

}  // namespace r2r
