// The supervisor thread (the daemon's main thread): signals (SIGTERM, SIGINT: finish the operation in flight,
// save, exit 0; SIGHUP: reload at the next boundary), the control socket, persistence of every operation's
// record (history line, then the state file; then the ack to the plant thread), events to subscribers, the
// systemd notifications (READY=1, STATUS=, WATCHDOG=1 while the plant thread's heartbeat is fresh).
#pragma once

#include <cstdint>
#include <ctime>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "control_server.hpp"
#include "daemon_options.hpp"
#include "history_store.hpp"
#include "metrics.hpp"
#include "realtime.hpp"
#include "shared.hpp"
#include "state_store.hpp"
#include "worker_link.hpp"

namespace r2r::daemon {

struct SupervisorSetup {
  std::string config_path;
  std::shared_ptr<const Config> config;
  DaemonOptions options;
  std::unique_ptr<StateStore> state_store;
  std::unique_ptr<HistoryStore> history;
  std::deque<nlohmann::json> recent;  // the newest records, oldest first
  std::vector<std::string> start_notes;  // the start's warnings about the state directory (status.history.notes)
  PersistedState committed;           // what the state file holds now
  std::unique_ptr<ControlServer> control;
  int signal_fd = -1;
  bool foreground = false;            // progress table on stdout
  std::int64_t operation_limit = -1;  // --operations
  RealtimeReport realtime;
  std::string control_socket, driver_socket, state_dir;
  std::function<void(DaemonOptions*)> apply_overrides;  // the command line's, re-applied on reload
  std::unique_ptr<MetricsServer> metrics;               // the /metrics endpoint (null: daemon.metrics.listen off)
};

class Supervisor final : public RequestHandler {
 public:
  Supervisor(Shared& shared, OutputQueue& out, CommandQueue& commands, StatusBoard& board, SupervisorSetup setup);
  ~Supervisor() override;

  // Runs until the daemon stops; the exit code (0: asked to stop, 1: operations left unsaved at the stop).
  int run();

  void on_request(ClientId client, const nlohmann::json& id, const std::string& method,
                  const nlohmann::json& params) override;
  void on_disconnect(ClientId client) override;

 private:
  // supervisor.cpp
  void on_signal();
  void reload();
  void begin_stop(int exit_code, const std::string& why);
  void drain_plant_events();
  void plant_event(nlohmann::json data);  // log, status.plant.last_error, the `plant` event
  void drain_worker();
  void persist(WorkerOutput& o);
  // Writes the unsaved outputs in order, each committed (and acked) as soon as it is on disk; stops at the
  // first the disk refuses (ENOSPC, EROFS, EIO), which stays first for the next try. False while any is left.
  bool flush_unsaved();
  bool write_one(WorkerOutput& o, std::string* why);
  bool save_pause();  // the state file with the current pause; false when it could not be written now
  void committed_record(WorkerOutput& o);
  nlohmann::json persistence_status() const;
  // What this start kept aside (quarantined segments) and its other warnings about the state directory.
  nlohmann::json history_status() const;
  void progress(const nlohmann::json& record);
  // Per-operation log lines (daemon.log.operations; auto: not when stderr is the journal), else a summary
  // line every daemon.log.summary_interval seconds (and at the stop).
  bool log_each_operation() const;
  void log_summary(bool force);
  void publish_metrics(bool force);  // the endpoint's text, at most every daemon.metrics.interval
  void report_late(std::int64_t operation);
  void watchdog();
  void notify_status(bool force);
  void publish(const std::string& kind, nlohmann::json data);
  void check_operate_waits();

  // control_methods.cpp
  nlohmann::json status() const;
  nlohmann::json params() const;
  void m_history(ClientId c, const nlohmann::json& id, const nlohmann::json& p);
  void m_strategy_select(ClientId c, const nlohmann::json& id, const nlohmann::json& p);
  void m_operate(ClientId c, const nlohmann::json& id, const nlohmann::json& p);
  void m_reset(ClientId c, const nlohmann::json& id, const nlohmann::json& p);
  void m_save(ClientId c, const nlohmann::json& id, const nlohmann::json& p);
  void m_subscribe(ClientId c, const nlohmann::json& id, const nlohmann::json& p);

  Shared& shared_;
  OutputQueue& out_;
  CommandQueue& commands_;
  StatusBoard& board_;
  SupervisorSetup s_;
  std::int64_t persisted_this_run_ = 0;
  bool stopping_ = false;
  int exit_code_ = 0;
  // Records and states the disk refused, oldest first: not acked (a driver keeps the captures, the simulated
  // plant waits), retried every second and with each new output, written in order once the disk takes them.
  std::deque<WorkerOutput> unsaved_;
  std::string persistence_error_;  // the last refusal ("" while saving works)
  std::time_t persistence_since_ = 0;
  std::time_t paused_since_ = 0;   // unix time of the `pause` in effect (0: not paused)
  std::int64_t last_persist_try_ns_ = 0;
  std::int64_t started_ns_ = 0;
  std::int64_t last_status_ns_ = 0;
  std::int64_t last_watchdog_ns_ = 0;
  std::uint64_t watchdog_usec_ = 0;
  bool watchdog_withheld_ = false;
  std::optional<nlohmann::json> last_plant_error_;
  std::int64_t plant_duplicates_ = 0;
  // capture → next profile of this run's planned operations (the first million), for the exit summary.
  std::vector<double> compute_us_, adapt_us_;
  bool progress_header_ = false;
  bool journal_ = false;  // stderr is the journal
  Metrics metrics_;
  std::int64_t last_metrics_ns_ = 0;
  struct Summary {
    std::int64_t since_ns = 0, first = 0, last = 0, count = 0, not_closed = 0;
    double J_last = 0, J_min = 0, J_max = 0;
    bool have_J = false;
    std::int64_t late_at = 0, errors_at = 0, strategy_errors_at = 0;
  } summary_;
  std::int64_t late_reported_ns_ = 0;  // the last log line about late operations (0: none yet)
  std::int64_t late_unreported_ = 0;

  static constexpr std::size_t kOperateRecords = 100;  // records in an `operate` reply (the newest)
  struct OperateWait {
    ClientId client;
    nlohmann::json id;
    std::int64_t remaining;
    std::int64_t count;
    std::vector<nlohmann::json> records;
    std::int64_t deadline_ns;
    std::int64_t errors_at_start;
    std::int64_t first = 0, last = 0;
  };
  std::vector<OperateWait> operate_waits_;
  // Commands sent to the worker that it may not have taken yet, so that `status` shows them at once.
  std::deque<std::pair<std::int64_t, std::string>> sent_;
  std::int64_t send(WorkerCommand c, std::string what);
  // Replies sent once the worker has taken command `seq` (so that a `status` after the reply shows its effect).
  struct CommandWait {
    ClientId client;
    nlohmann::json id;
    std::int64_t seq;
    nlohmann::json result;
  };
  std::vector<CommandWait> command_waits_;
  void check_command_waits();
};

}  // namespace r2r::daemon
