// The adaptation worker: everything between a capture and the next profile. For each operation the plant
// thread hands over it starts the strategy's turn when the operation played the strategy's ask (tell, best,
// save_state, ask, on the runner's thread: strategy_runner.hpp), applying pending changes (strategy.select,
// reset, reload) at that boundary; meanwhile it computes the costs and metrics, updates R̂, counts failures,
// raises the alarm and publishes the best θ̂'s profile with the new R̂. It then waits for the turn until the
// budget after the capture (daemon.adaptation.budget) is over: an answer in time becomes the next plan at once
// (OperationCycle), the record says how long it all took and goes to the supervisor for persistence. A turn
// that is not done by then is *late*: the record goes without it, the plant plays the best θ̂ if it needs a
// profile before the answer (kind `late`, not told), and the answer becomes the next plan whenever it comes.
// The worker owns the strategies; only the runner's thread calls into them while a turn runs.
//
// A misbehaving plugin is contained here (docs/daemon.md, "A misbehaving strategy"): an error, an exception or a
// non-finite θ̂ is a PluginError (event `strategy_error`, status.strategy.last_error) and the operation falls
// back to the best θ̂ so far.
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
#include "strategy_runner.hpp"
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
  // The strategy's turn after `slot` (which played its ask; null: the first turn of a run): pending changes are
  // applied here, the old strategy gets its last tell and the new one plans.
  void begin_turn(const OpSlot* slot);
  // What a finished turn says about the operation it told.
  struct TurnEnd {
    bool told = true;        // false: its tell failed
    std::string tell_error;  // the plugin's message then
    double strategy_us = 0;  // how long the turn took
    // Its pieces (CLOCK_MONOTONIC ns, StrategyRunner::Result; saved_ns 0 while the save runs): turn_us.
    std::int64_t started_ns = 0, woke_ns = 0, told_ns = 0, best_ns = 0, asked_ns = 0, saved_ns = 0;
  };
  // Takes the turn's answer: its errors, best θ̂, and its ask as the next plan (the runner is saving then).
  TurnEnd take_answer();
  // Takes the turn's saved state (the runner has finished); when it was saved (CLOCK_MONOTONIC ns).
  std::int64_t take_saved();
  // Takes a finished turn: its answer (unless taken already) and its saved state.
  TurnEnd finish_turn();
  // Waits for the running turn's answer (`answer`) or its end until `deadline_ns` (or a stop); true when it is
  // there.
  bool wait_for_turn(std::int64_t deadline_ns, bool answer = false);
  std::optional<StrategyInstance> apply_pending();
  void apply_reload(const WorkerCommand& c, std::optional<StrategyInstance>* replacement);
  void publish_next(const StrategyRunner::Result& r, double R_hat);
  void plugin_error(const char* call, const std::string& message, nlohmann::json code, std::int64_t operation);
  std::int64_t publish_best();  // when it was published (CLOCK_MONOTONIC ns), 0 when nothing was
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
  std::optional<StrategyInstance> strategy_;  // plans the next operations
  std::optional<StrategyInstance> retired_;   // replaced at a boundary: kept until its last tell is done
  // The model-adequacy alarm (§11), restarted with every strategy and config change (the strategy converges
  // anew); not persisted: after a restart it warms up again.
  std::optional<AdequacyMonitor> adequacy_;
  void reset_adequacy();
  void observe_adequacy(std::int64_t operation, double J, const Capture& c, const Profile& profile, const Theta& used);
  StrategyRunner runner_;  // after the strategies: destroyed first, it waits for a turn still running in them
  std::optional<Theta> best_;  // the strategy's best θ̂ (and cost) from its last turn: read while one runs
  double best_cost_ = 0;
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
  double plan_R_hat_;            // θ7 of the next plan: the latest usable R̂ (at start, the saved planned_R_hat)
  bool next_published_ = false;  // the strategy's ask is with the plant, not played yet (no turn runs meanwhile)
  bool started_ = false;
  bool abandoned_ = false;
  std::int64_t next_ready_ns_ = 0;    // when the last next plan was published
  std::int64_t busy_since_ns_ = 0;    // the running turn's start (0: none)
  // The worker's last sleep for work (poll on wake_worker), CLOCK_MONOTONIC: a record tells from them whether its
  // capture found the worker asleep (then received_us is mostly the kernel waking it: woke_us) or still busy.
  std::int64_t slept_ns_ = 0, woke_ns_ = 0;
  std::int64_t turns_ = 0;
  double max_turn_s_ = 0, last_turn_s_ = 0;
  PersistedState state_;
  std::deque<WorkerCommand> pending_;
  std::int64_t commands_seen_ = 0;
};

}  // namespace r2r::daemon
