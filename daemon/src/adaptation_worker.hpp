// The adaptation worker: everything between a capture and the next profile. For each operation the plant
// thread hands over it computes the costs and metrics, tells the strategy (only for the operation that played
// the strategy's ask), updates R̂, counts failures and raises the alarm, then — at the operation boundary —
// applies pending changes (strategy.select, reset, reload), saves the strategy's state, asks for the next θ̂
// and computes its profile (OperationCycle), refreshes the best-θ̂ profile, and hands the record to the
// supervisor for persistence. It owns the strategy: no other thread calls into the plugin after start, except
// the asker's, which runs the ask alone (strategy_asker.hpp).
//
// A misbehaving plugin is contained here (docs/daemon.md, "A misbehaving strategy"): an error, an exception or a
// non-finite θ̂ is a PluginError (event `strategy_error`, status.strategy.last_error) and the operation falls
// back to the best θ̂ so far; an ask that has not answered within kAskPatience leaves the plant with stand-in
// plans of the best θ̂ (not told) until it does.
#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "daemon_options.hpp"
#include "r2r/adapt/adequacy.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/experiment/operation_cycle.hpp"
#include "shared.hpp"
#include "strategy_asker.hpp"
#include "strategy_factory.hpp"
#include "worker_link.hpp"

namespace r2r::daemon {

// What the plant thread is configured with under a config (the worker sends it again on reload).
ExecutorSettings make_executor_settings(const Config& config, const DaemonOptions& options);

struct WorkerSetup {
  std::shared_ptr<const Config> config;
  DaemonOptions options;
  PersistedState state;      // restored, or fresh (operations 0); strategy_state already loaded into `strategy`
  MadeStrategy strategy;     // created (and restored) by the caller
  StrategySpec spec;         // the running selection
  StrategySpec config_spec;  // the config's selection
};

class AdaptationWorker {
 public:
  AdaptationWorker(Shared& shared, OutputQueue& out, CommandQueue& commands, StatusBoard& board, WorkerSetup setup);
  ~AdaptationWorker();
  AdaptationWorker(const AdaptationWorker&) = delete;
  AdaptationWorker& operator=(const AdaptationWorker&) = delete;

  // Publishes the first plans (when R̂ is known); called before the plant thread starts.
  void start();
  // The thread's body; returns when the plant thread is done and every operation it handed over is processed
  // (and an ask still running has answered, or daemon.safety.stop_timeout has passed).
  void run();
  // The strategy's ask did not answer by the stop: its thread still runs inside the plugin, so this worker,
  // which owns the strategy and the asker, must not be destroyed (the process exits around it).
  bool abandoned() const { return abandoned_; }

 private:
  bool take_commands();
  void process(OpSlot* slot);
  void boundary();
  void apply_pending();
  void apply_reload(const WorkerCommand& c);
  void plan_next(double R_hat);
  void publish_next(double R_hat, bool answered);
  void cache_best();
  void plugin_error(const char* call, const std::string& message, nlohmann::json code, std::int64_t operation);
  void publish_best();
  void publish_safe();
  PlanSlot* free_plan();
  void reclaim();
  void event(const char* name, nlohmann::json data);
  void raise_alarm(const std::string& reason);
  // Whether a capture's R̂ may be used (§5: θ7 of the next operation): within daemon.safety.R_hat_factor of
  // the power-up measurement. *why says what was wrong when not.
  bool plausible_R_hat(double R_hat, std::string* why) const;
  void plant_error(std::int64_t operation, const std::string& message);
  void refresh_status();
  PersistedState snapshot() const;
  Theta normalised(Theta theta, double R_hat) const;

  Shared& shared_;
  OutputQueue& out_;
  CommandQueue& commands_;
  StatusBoard& board_;
  std::shared_ptr<const Config> config_;
  DaemonOptions options_;
  std::optional<StrategyInstance> strategy_;
  // The model-adequacy alarm (§11), restarted with every strategy and config change (the strategy converges
  // anew); not persisted: after a restart it warms up again.
  std::optional<AdequacyMonitor> adequacy_;
  void reset_adequacy();
  void observe_adequacy(std::int64_t operation, double J, const Capture& c, const Profile& profile, double R_hat);
  StrategyAsker asker_;  // after strategy_: destroyed first, it waits for an ask still running in the plugin
  std::optional<Theta> best_;  // the strategy's best θ̂ (and cost) before its current ask: read while it runs
  double best_cost_ = 0;
  bool stand_in_ = false;      // the outstanding next plan is a stand-in for an ask still running: not told
  nlohmann::json last_error_;  // the last PluginError (status.strategy.last_error), null when none
  StrategySpec spec_, config_spec_;
  std::string fingerprint_, version_;
  std::unique_ptr<OperationCycle> cycle_;
  int samples_;
  std::vector<std::unique_ptr<PlanSlot>> plans_;
  std::vector<PlanSlot*> free_plans_;
  double R_hat_;
  double planned_R_hat_;
  double power_up_R_hat_;  // the centre of the plausible range of a capture's R̂ (NaN: not known yet)
  bool have_R_hat_;
  bool ask_outstanding_ = false;
  bool started_ = false;
  bool abandoned_ = false;
  PersistedState state_;
  std::deque<WorkerCommand> pending_;
  std::int64_t commands_seen_ = 0;
};

}  // namespace r2r::daemon
