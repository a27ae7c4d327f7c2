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

#include <cmath>
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "daemon_options.hpp"
#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/experiment/operation_pipeline.hpp"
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
  // At the stop: a turn still running is waited for daemon.safety.stop_timeout, then abandoned.
  void finish_at_stop();
  // The state changed between operations (a reset, a save that ended after its record): commit it.
  void push_state();
  // One operation the plant thread handed over: the pipeline's stages (operation_pipeline.hpp) with the daemon's
  // part in between (OperationHost: the turn, the counters and the safety alarm, the deadline rule), then its
  // record for the supervisor.
  void process(OpSlot* slot);
  struct OperationHost;
  // What the pipeline's reading and R̂ mean to the daemon: the plant errors, the counters, the safety alarm.
  void count_operation(const OpSlot& slot, const OperationOutcome& outcome);

  // The strategy's turn (worker_turn.cpp). A turn starts after `slot` (which played its ask; null: the first turn
  // of a run) with the observation of it: pending changes are applied here, the old strategy gets its last tell
  // and the new one plans.
  void begin_turn(const OpSlot* slot, const Observation* observation);
  // What a finished turn says about the operation it told.
  struct TurnEnd {
    bool told = true;        // false: its tell failed
    std::string tell_error;  // the plugin's message then
    double strategy_us = 0;  // how long the turn took
    // Its pieces (CLOCK_MONOTONIC ns, StrategyRunner::Result; saved_ns 0 while the save runs): turn_us.
    std::int64_t started_ns = 0, woke_ns = 0, told_ns = 0, best_ns = 0, asked_ns = 0, saved_ns = 0;
  };
  // Time the worker spent waiting for the runner during one operation (excluded from adapt_us), and when it
  // last saw what it waited for.
  struct Waits {
    std::int64_t waited_ns = 0, seen_ns = 0;
  };
  // What the deadline rule decided about the next operation's profile (docs/daemon.md, "The deadline").
  struct Answer {
    bool turn = false;              // the operation started a turn (it played the strategy's ask)
    bool in_time = false;           // that turn answered within the budget: its plan is the next profile
    TurnEnd end;                    // the turn's answer, when in time
    std::int64_t seen_ns = 0;       // when the worker saw the answer
    std::int64_t ready_ns = 0;      // when the first profile the plant may play next was ready (0: none)
    std::int64_t deadline_ns = 0;   // capture + budget
  };
  // Waits up to the budget after `slot`'s capture for the turn it started (`turn`), publishing the best θ̂'s
  // profile as the fallback, and counts late answers and missed deadlines.
  Answer await_answer(const OpSlot& slot, bool turn, Waits* waits);
  // Before a turn after `slot`: the save of the turn it played the answer of, if that still runs.
  void await_save_before_turn(const OpSlot& slot, Waits* waits);
  // wait_for_turn, with the wait counted in `waits`.
  bool timed_wait(Waits* waits, std::int64_t until_ns, bool answer);
  // Takes the turn's answer: its errors, best θ̂, and its ask as the next plan (the runner is saving then).
  TurnEnd take_answer();
  // Takes the turn's saved state (the runner has finished); when it was saved (CLOCK_MONOTONIC ns).
  std::int64_t take_saved();
  // Takes a finished turn: its answer (unless taken already) and its saved state.
  TurnEnd finish_turn();
  // Waits for the running turn's answer (`answer`) or its end until `deadline_ns` (or a stop); true when it is
  // there.
  bool wait_for_turn(std::int64_t deadline_ns, bool answer = false);
  // The record of `slot` for the supervisor: the pipeline's outcome, the turn and the times.
  nlohmann::json operation_record(const OpSlot& slot, const OperationOutcome& outcome, const Answer& answer,
                                  const StrategyProblem& problem, const std::string& planned_by,
                                  std::int64_t t0, const Waits& waits) const;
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
  // The measurement chain in the model: the config's model.chain, with what the attached driver's hello reports
  // where the config does not set a value (driver_chain.hpp). Before pipeline_, whose options read it.
  proto::HelloChain hello_chain_;
  std::string chain_sources_;
  // The post-capture stages: the armature reading, R̂ (θ7 of the next plans: pipeline_.R_hat()) and its
  // plausibility, the metrics and the model-adequacy alarm (§11), restarted with every strategy and config change
  // (the strategy converges anew; not persisted: after a restart it warms up again).
  OperationPipeline pipeline_;
  PipelineOptions pipeline_options() const;
  void reset_adequacy();
  // Journals a transition of the adequacy condition after `outcome` (once per transition).
  void adequacy_event(const OperationOutcome& outcome);
  void consistency_event(const OperationOutcome& outcome);
  StrategyRunner runner_;  // after the strategies: destroyed first, it waits for a turn still running in them
  std::optional<Theta> best_;  // the strategy's best θ̂ (and cost) from its last turn: read while one runs
  double best_cost_ = 0;
  nlohmann::json last_error_;  // the last PluginError (status.strategy.last_error), null when none
  StrategySpec spec_, config_spec_;
  std::string fingerprint_, version_;
  std::unique_ptr<OperationCycle> cycle_;
  // The chain of `config` and the hello in the plan and the pipeline; a new OperationCycle when it changed.
  void use_chain(const Config& config);
  int samples_;
  std::vector<std::unique_ptr<PlanSlot>> plans_;
  std::vector<PlanSlot*> free_plans_;
  double planned_R_hat_;
  bool have_R_hat_;
  double plan_R_hat_;            // θ7 of the next plan: the latest usable R̂ (at start, the saved planned_R_hat)
  nlohmann::json last_R_hat_dispute_;  // the last capture whose R̂ disagreed with what it shows (null: none)
  bool R_hat_disputing_ = false;       // the last capture that could tell disagreed
  bool chain_contradicted_ = false;    // the last capture's pipeline found the configured chain contradicted
  double last_R_capture_ = std::nan("");  // Ω, what the last capture that could tell showed of R
  bool next_published_ = false;  // the strategy's ask is with the plant, not played yet (no turn runs meanwhile)
  bool started_ = false;
  bool abandoned_ = false;
  std::int64_t next_ready_ns_ = 0;    // when the last next plan was published
  std::int64_t busy_since_ns_ = 0;    // the running turn's start (0: none)
  // The worker's last sleep for work (poll on wake_worker), CLOCK_MONOTONIC: a record tells from them whether its
  // capture found the worker asleep (then received_us is mostly the kernel waking it: woke_us) or still busy.
  std::int64_t slept_ns_ = 0, woke_ns_ = 0;
  std::int64_t turns_ = 0, turns_untold_ = 0;  // turns that told an operation; turns that only asked
  // The running strategy (since the start, a selection or a reset) has not answered yet: the operations played
  // meanwhile played the best θ̂ so far (θ_nom at first), which it never shaped. Counted, journaled once, said in
  // the status and in an alarm's reason (docs/daemon.md, "A strategy that has not answered yet").
  bool first_answer_pending_ = true;
  std::int64_t before_first_answer_ = 0;  // operations played so
  double max_turn_s_ = 0, last_turn_s_ = 0;
  PersistedState state_;
  std::deque<WorkerCommand> pending_;
  std::int64_t commands_seen_ = 0;
};

}  // namespace r2r::daemon
