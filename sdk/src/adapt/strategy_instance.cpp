#include "r2r/adapt/strategy_instance.hpp"

#include <cmath>
#include <new>
#include <string>
#include <vector>

namespace r2r {
namespace {

r2r_error fresh_error() {
  r2r_error e;
  e.code = R2R_OK;
  e.message[0] = '\0';
  return e;
}

// The plugin may forget the NUL; never read past the buffer.
std::string message_of(const r2r_error& e) {
  std::size_t n = 0;
  while (n < R2R_ERROR_MESSAGE_SIZE && e.message[n] != '\0') ++n;
  return std::string(e.message, n);
}

// θ̂ crosses as θ1..θ10 between 1.1 peers and as θ1..θ9 to a 1.0 plugin, which knows no θ10.
std::size_t theta_size_for(const StrategyPlugin& plugin) {
  return plugin.api_minor >= 1 ? R2R_THETA_SIZE_1_1 : R2R_THETA_SIZE;
}

// Appends the plugin's state bytes; must not throw through the plugin's C frames.
std::int32_t append_bytes(void* context, const char* bytes, std::size_t len) {
  try {
    static_cast<std::string*>(context)->append(bytes, len);
    return 0;
  } catch (...) {
    return 1;
  }
}

}  // namespace

StrategyCreate StrategyInstance::create(const StrategyPlugin& plugin, const StrategyProblem& problem) {
  StrategyCreate result;
  if (plugin.api == nullptr) {
    result.error = {PluginErrorKind::invalid_problem, plugin.file.string(),
                    "strategy plugin '" + plugin.id + "' was not loaded", 0};
    return result;
  }
  const std::string invalid = problem.validate();
  if (!invalid.empty()) {
    result.error = {PluginErrorKind::invalid_problem, plugin.file.string(),
                    "inconsistent problem for strategy '" + plugin.id + "':\n" + invalid, 0};
    return result;
  }
  const std::vector<int> adapted = problem.adapted_or_default();
  if (plugin.api_minor < 1 && problem.adapts(Theta::kEddy)) {
    result.error = {PluginErrorKind::model_unsupported, plugin.file.string(),
                    "strategy '" + plugin.id + "' (" + plugin.file.string() + ") implements plugin ABI " +
                        std::to_string(plugin.abi_major) + "." + std::to_string(plugin.api_minor) +
                        ", which cannot adapt theta10 (the extended model's eddy loop, model.eddy): rebuild it "
                        "against the r2r SDK (ABI 1.1), or leave theta10 out of the strategy's adapted list",
                    0};
    return result;
  }
  const std::vector<std::int32_t> adapted32(adapted.begin(), adapted.end());
  const std::vector<double> lower = problem.lower_or_default(), upper = problem.upper_or_default();

  r2r_problem p{};
  p.struct_size = sizeof(r2r_problem);
  p.mapping = problem.mapping == Mapping::stops ? R2R_MAPPING_STOPS : R2R_MAPPING_PAPER;
  for (int j = 1; j <= static_cast<int>(R2R_THETA_SIZE); ++j) p.theta_nominal[j - 1] = problem.theta_nominal(j);
  p.adapted = adapted32.data();
  p.n_adapted = adapted32.size();
  p.lower = lower.data();
  p.upper = upper.data();
  p.initial_step = problem.initial_step;
  p.seed = problem.seed;
  p.options_yaml = problem.options_yaml.data();
  p.options_yaml_len = problem.options_yaml.size();
  p.t_p = problem.timeline.t_p;
  p.T = problem.timeline.T;
  p.t_f = problem.timeline.t_f;
  p.f_s = problem.timeline.f_s;
  p.margin = problem.timeline.margin;
  p.margin_ramp = problem.timeline.margin_ramp;
  p.u_min = problem.supply.u_min;
  p.u_max = problem.supply.u_max;
  p.z_min = problem.z_min;
  p.z_max = problem.z_max;
  p.theta10_nominal = problem.theta_nominal(Theta::kEddy);
  p.theta10_scale = problem.theta10_scale;
  p.theta10_step = problem.theta10_step;
  p.sensor_gain = problem.sensor.gain;
  p.sensor_offset = problem.sensor.offset;
  p.sensor_cutoff = problem.sensor.cutoff;
  p.sensor_q = problem.sensor.q;
  p.sensor_delay = problem.sensor.delay;
  p.sensor_order = problem.sensor.order;

  r2r_error err = fresh_error();
  r2r_strategy_handle* h = plugin.api->create(&p, &err);
  if (h == nullptr) {
    const std::string why = message_of(err);
    result.error = {PluginErrorKind::create_failed, plugin.file.string(),
                    "strategy '" + plugin.id + "' (" + plugin.file.string() +
                        ") refused to start: " + (why.empty() ? "no reason given" : why),
                    err.code == R2R_OK ? R2R_ERR_INTERNAL : err.code};
    return result;
  }
  result.instance = StrategyInstance(plugin, problem, h);
  return result;
}

StrategyInstance::StrategyInstance(StrategyInstance&& other) noexcept
    : plugin_(std::move(other.plugin_)), problem_(std::move(other.problem_)), handle_(other.handle_) {
  other.handle_ = nullptr;
}

StrategyInstance& StrategyInstance::operator=(StrategyInstance&& other) noexcept {
  if (this != &other) {
    if (handle_ != nullptr) plugin_.api->destroy(handle_);
    plugin_ = std::move(other.plugin_);
    problem_ = std::move(other.problem_);
    handle_ = other.handle_;
    other.handle_ = nullptr;
  }
  return *this;
}

StrategyInstance::~StrategyInstance() {
  if (handle_ != nullptr) plugin_.api->destroy(handle_);
}

StrategyStatus StrategyInstance::status_of(std::int32_t code, const r2r_error& error) const {
  if (code == R2R_OK) return {};
  const std::string why = message_of(error);
  return {code, "strategy '" + plugin_.id + "': " + (why.empty() ? "failed without a message" : why)};
}

StrategyStatus StrategyInstance::ask(Theta* theta_hat) {
  if (handle_ == nullptr) return {R2R_ERR_PROTOCOL, "strategy instance was moved from"};
  double out[R2R_THETA_SIZE_1_1];
  for (double& v : out) v = std::nan("");
  const std::size_t n = theta_size_for(plugin_);
  if (n < R2R_THETA_SIZE_1_1) out[Theta::kEddy - 1] = problem_.theta_nominal(Theta::kEddy);  // a 1.0 plugin
  r2r_error err = fresh_error();
  const StrategyStatus s = status_of(plugin_.api->ask(handle_, out, n, &err), err);
  if (!s.ok()) return s;
  for (int j = 1; j <= Theta::kSize; ++j) {
    if (!std::isfinite(out[j - 1]))
      return {R2R_ERR_INTERNAL, "strategy '" + plugin_.id + "' asked a non-finite θ̂" + std::to_string(j)};
    (*theta_hat)(j) = out[j - 1];
  }
  return s;
}

StrategyStatus StrategyInstance::tell(const Observation& o) {
  if (handle_ == nullptr) return {R2R_ERR_PROTOCOL, "strategy instance was moved from"};
  if (o.i.size() != o.y2_hat.size() || o.i.size() != o.u.size())
    return {R2R_ERR_INVALID_ARGUMENT, "observation of operation " + std::to_string(o.operation) + ": " +
                                          std::to_string(o.i.size()) + " current, " +
                                          std::to_string(o.y2_hat.size()) + " predicted and " +
                                          std::to_string(o.u.size()) + " voltage samples"};
  r2r_observation c{};
  c.struct_size = sizeof(r2r_observation);
  c.flags = (o.fallback ? R2R_OBS_FALLBACK : 0u) | (o.asked_feasible ? R2R_OBS_ASKED_FEASIBLE : 0u) |
            (o.asked_in_bounds ? R2R_OBS_ASKED_IN_BOUNDS : 0u) | (o.closed_known ? R2R_OBS_CLOSED_KNOWN : 0u) |
            (o.closed_in_window ? R2R_OBS_CLOSED_IN_WINDOW : 0u) | (o.failure ? R2R_OBS_FAILURE : 0u) |
            (o.impact_measured ? R2R_OBS_IMPACT_MEASURED : 0u);
  c.operation = o.operation;
  for (int j = 1; j <= static_cast<int>(R2R_THETA_SIZE); ++j) {
    c.theta_asked[j - 1] = o.theta_asked(j);
    c.theta_used[j - 1] = o.theta_used(j);
  }
  c.theta10_asked = o.theta_asked(Theta::kEddy);
  c.theta10_used = o.theta_used(Theta::kEddy);
  c.forced_cost = o.forced_cost;
  c.n = o.i.size();
  c.i = o.i.data();
  c.y2_hat = o.y2_hat.data();
  c.u = o.u.data();
  c.f_s = o.f_s;
  c.v_c = o.v_c;
  c.v_c_first = o.v_c_first;
  c.R_hat = o.R_hat;
  r2r_error err = fresh_error();
  return status_of(plugin_.api->tell(handle_, &c, &err), err);
}

StrategyStatus StrategyInstance::best(Theta* theta_hat, double* cost) {
  if (handle_ == nullptr) return {R2R_ERR_PROTOCOL, "strategy instance was moved from"};
  double out[R2R_THETA_SIZE_1_1];
  const std::size_t n = theta_size_for(plugin_);
  out[Theta::kEddy - 1] = problem_.theta_nominal(Theta::kEddy);  // a 1.0 plugin writes θ1..θ9 only
  double c = std::nan("");
  r2r_error err = fresh_error();
  const StrategyStatus s = status_of(plugin_.api->best(handle_, out, n, &c, &err), err);
  if (!s.ok()) return s;
  for (int j = 1; j <= Theta::kSize; ++j) (*theta_hat)(j) = out[j - 1];
  *cost = c;
  return s;
}

StrategyStatus StrategyInstance::save_state(std::string* bytes) {
  if (handle_ == nullptr) return {R2R_ERR_PROTOCOL, "strategy instance was moved from"};
  std::string out;
  r2r_error err = fresh_error();
  const StrategyStatus s = status_of(plugin_.api->save_state(handle_, &append_bytes, &out, &err), err);
  if (s.ok()) *bytes = std::move(out);
  return s;
}

StrategyStatus StrategyInstance::load_state(std::string_view bytes) {
  if (handle_ == nullptr) return {R2R_ERR_PROTOCOL, "strategy instance was moved from"};
  r2r_error err = fresh_error();
  return status_of(plugin_.api->load_state(handle_, bytes.data(), bytes.size(), &err), err);
}

}  // namespace r2r
