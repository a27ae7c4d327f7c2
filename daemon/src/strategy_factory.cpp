#include "strategy_factory.hpp"

#include <csignal>
#include <cstdio>

#include <pthread.h>

#include <nlohmann/json.hpp>

#include "crc32.hpp"
#include "r2r/experiment/device_run.hpp"

namespace r2r::daemon {

StrategyProblem daemon_problem(const Config& config, const StrategySpec& spec) {
  return strategy_problem(config, spec, config.device.seed);
}

std::string problem_fingerprint(const StrategyProblem& p) {
  // Everything that changes what a strategy would ask or how it ranks: a state saved under another problem is
  // not continued silently.
  nlohmann::json j;
  // θ1..θ9, and the extended model only when it is on: states saved before θ10 existed keep their fingerprint.
  j["theta_nominal"] = std::vector<double>(p.theta_nominal.v.begin(), p.theta_nominal.v.begin() + Theta::kSize - 1);
  if (p.eddy)
    j["model"] = {{"eddy", true}, {"theta10_nominal", p.theta_nominal(Theta::kEddy)},
                  {"theta10_scale", p.theta10_scale}, {"theta10_step", p.theta10_step}};
  j["mapping"] = to_string(p.mapping);
  j["adapted"] = p.adapted_or_default();
  j["lower"] = p.lower_or_default();
  j["upper"] = p.upper_or_default();
  j["initial_step"] = p.initial_step;
  j["seed"] = p.seed;
  j["options"] = p.options_yaml;
  j["timeline"] = {p.timeline.t_p, p.timeline.T, p.timeline.t_f, p.timeline.f_s, p.timeline.margin,
                   p.timeline.margin_ramp};
  j["supply"] = {p.supply.u_min, p.supply.u_max};
  j["stops"] = {p.z_min, p.z_max};
  // The sensor only when the model has one: states saved before it was part of the problem keep their fingerprint.
  if (p.sensor.active())
    j["sensor"] = {p.sensor.gain, p.sensor.offset, p.sensor.cutoff, p.sensor.order, p.sensor.q, p.sensor.delay};
  const std::string text = j.dump();
  char hex[9];
  std::snprintf(hex, sizeof hex, "%08x", crc32_of(text.data(), text.size()));
  return hex;
}

namespace {

// A plugin may start threads when it is loaded or created (nlopt's worker). They inherit the creating thread's
// signal mask, and a thread that does not block SIGTERM takes the daemon's stop signal with its default action:
// the process ends without finishing its operation or saving. So every strategy is made with the daemon's
// signals blocked, whatever the caller's mask (check_config runs before main blocks them), which is restored.
class DaemonSignalsBlocked {
 public:
  DaemonSignalsBlocked() {
    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGTERM);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &mask, &previous_);
  }
  ~DaemonSignalsBlocked() { pthread_sigmask(SIG_SETMASK, &previous_, nullptr); }
  DaemonSignalsBlocked(const DaemonSignalsBlocked&) = delete;
  DaemonSignalsBlocked& operator=(const DaemonSignalsBlocked&) = delete;

 private:
  sigset_t previous_;
};

}  // namespace

MadeStrategy make_strategy(const Config& config, const StrategySpec& spec) {
  const DaemonSignalsBlocked blocked;
  MadeStrategy out;
  const PluginLoad found = find_strategy(spec.id);
  if (!found.ok()) {
    out.error = found.error.message;
    out.error_key = "strategy.id";
    return out;
  }
  const StrategyProblem problem = daemon_problem(config, spec);
  StrategyCreate made = StrategyInstance::create(*found.plugin, problem);
  if (!made.ok()) {
    out.error = made.error.message;
    out.error_key = "strategy.options";
    return out;
  }
  out.instance.emplace(std::move(*made.instance));
  out.fingerprint = problem_fingerprint(problem);
  out.version = found.plugin->version;
  out.file = found.plugin->file.string();
  return out;
}

}  // namespace r2r::daemon
