// One created strategy, owned by the host: the C++ face of a plugin handle.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "r2r/adapt/observation.hpp"
#include "r2r/adapt/plugin_loader.hpp"
#include "r2r/adapt/strategy_problem.hpp"
#include "r2r/model/theta.hpp"

namespace r2r {

// The outcome of one call into a strategy: code is R2R_OK or an R2R_ERR_* of strategy_abi.h; message says why,
// prefixed with the strategy's id. Never an exception: the runner decides what a failed call means.
struct StrategyStatus {
  std::int32_t code = R2R_OK;
  std::string message;
  bool ok() const { return code == R2R_OK; }
};

struct StrategyCreate;

// Move-only (copying would destroy the plugin handle twice); destroys the handle exactly once. Not thread-safe:
// one thread at a time per instance; distinct instances are independent.
class StrategyInstance {
 public:
  // Validates the problem, then calls the plugin's create.
  static StrategyCreate create(const StrategyPlugin& plugin, const StrategyProblem& problem);

  StrategyInstance(StrategyInstance&& other) noexcept;
  StrategyInstance& operator=(StrategyInstance&& other) noexcept;
  StrategyInstance(const StrategyInstance&) = delete;
  StrategyInstance& operator=(const StrategyInstance&) = delete;
  ~StrategyInstance();

  // The next θ̂. Besides the plugin's own errors, fails with R2R_ERR_INTERNAL if the plugin returned a
  // non-finite component (a plugin's θ̂ is never trusted). Bounds are the runner's check: problem().in_bounds.
  StrategyStatus ask(Theta* theta_hat);
  // Fails with R2R_ERR_INVALID_ARGUMENT, without calling the plugin, if i, y2_hat, u differ in length.
  StrategyStatus tell(const Observation& observation);
  StrategyStatus best(Theta* theta_hat, double* cost);
  StrategyStatus save_state(std::string* bytes);
  StrategyStatus load_state(std::string_view bytes);

  const StrategyPlugin& plugin() const { return plugin_; }
  const StrategyProblem& problem() const { return problem_; }

 private:
  StrategyInstance(StrategyPlugin plugin, StrategyProblem problem, r2r_strategy_handle* handle)
      : plugin_(std::move(plugin)), problem_(std::move(problem)), handle_(handle) {}
  StrategyStatus status_of(std::int32_t code, const r2r_error& error) const;

  StrategyPlugin plugin_;
  StrategyProblem problem_;
  r2r_strategy_handle* handle_ = nullptr;
};

struct StrategyCreate {
  std::optional<StrategyInstance> instance;  // set on success (instance is move-only)
  PluginError error;                         // invalid_problem or create_failed otherwise
  bool ok() const { return instance.has_value(); }
};

}  // namespace r2r
