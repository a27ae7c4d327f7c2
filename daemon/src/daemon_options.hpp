// The `daemon` section of the config file (docs/daemon.md): what r2rd does besides the operation itself —
// which plant, when operations happen, where state and sockets live, safety, persistence, real time.
#pragma once

#include <sys/types.h>

#include <map>
#include <string>
#include <vector>

#include "r2r/config/config.hpp"

namespace r2r::daemon {

enum class PlantKind { sim, socket };
enum class Trigger {
  periodic,    // sim: an operation every 1/rate seconds
  manual,      // sim: only on the `operate` command
  continuous,  // sim: the next operation as soon as the previous one is durable (benchmarks, tests)
};
enum class PullInRequest { always, never };
// daemon.log.operations: one log line per operation always, never, or unless stderr is the journal (auto).
enum class LogOperations { automatic, always, never };

const char* to_string(PlantKind k);
const char* to_string(Trigger t);
const char* to_string(PullInRequest p);
const char* to_string(LogOperations l);

struct DaemonOptions {
  PlantKind plant = PlantKind::sim;
  std::string state_dir;                // "" : $STATE_DIRECTORY, else /var/lib/r2rd

  // control socket
  std::string control_socket;           // "" : $RUNTIME_DIRECTORY/control.sock, else /run/r2rd/control.sock
  std::string control_group;            // group owning the sockets ("" : the process's)
  unsigned control_mode = 0660;         // of the control socket: 0600, 0660, or 0666 (read-only for outsiders)
  int control_max_line = 65536;         // bytes of one request line
  int control_max_clients = 16;
  int control_event_queue = 256;        // events queued per subscriber before the oldest are dropped
  int control_max_subscribers = 8;      // clients subscribed at once
  int control_max_pending = 16;         // requests of one client waiting for their (deferred) reply
  double control_idle_timeout = 30.0;   // s: a client that sends nothing, awaits no reply and is not subscribed

  // sim plant
  Trigger trigger = Trigger::periodic;
  double rate = 10.0;                   // Hz, periodic trigger

  // socket plant
  std::string driver_socket;            // "" : next to the control socket, driver.sock
  double capture_timeout = 1.0;         // s from sending a profile to the end of its capture
  double driver_idle_timeout = 30.0;    // s without any frame from the driver: it is considered gone
  double heartbeat_interval = 1.0;      // s, announced to the driver
  PullInRequest pull_in = PullInRequest::always;
  int max_unacked = 4;                  // captures a driver may hold unacknowledged
  double max_impact_speed = 10.0;       // m/s: a measured v_c beyond this is not physics (the capture is rejected)
  std::string driver_user;              // the driver's peer may be this user ("" : the daemon's own) ...
  std::string driver_group;             // ... or a member of this group ("" : the sockets' group)

  // adaptation
  double budget = 1e-3;                 // s from a capture to the next operation's profile (docs/daemon.md, "Deadline")

  // safety
  int max_consecutive_failures = 50;    // operations not closed in the window before the safe profile
  double R_hat_factor = 2.0;            // a capture's R̂ outside [R̂₀/f, R̂₀·f] (R̂₀: power-up) is implausible
  double R_hat_tolerance = 0.05;        // a capture's R̂ this share (+ noise) off what the capture shows is disputed
  double stop_timeout = 5.0;            // s a stop waits for a strategy call in progress before abandoning it

  // history and persistence
  int history_segment_operations = 10000;
  int history_keep_segments = 10;
  int history_memory = 1000;            // records kept in memory for `history` and subscribers
  bool fsync = true;                    // false only for tests on throw-away directories

  // real time (the plant thread)
  bool realtime = false;                // SCHED_FIFO + mlockall
  int realtime_priority = 50;           // 1..99
  bool realtime_required = false;       // refuse to start when the system refuses real time

  // watchdog and logs
  double heartbeat_timeout = 5.0;       // s: the plant thread's heartbeat older than this stops WATCHDOG=1
  LogOperations log_operations = LogOperations::automatic;
  double log_summary_interval = 60.0;   // s between summary lines while operations are not logged one by one (0: none)
  std::string log_level = "info";       // trace, debug, info, warn, error

  // metrics (docs/daemon.md, "Operations")
  std::string metrics_listen;           // "" : no endpoint; else HOST:PORT of the Prometheus endpoint /metrics
  double metrics_interval = 0.5;        // s: the served text is at most this old

  // Every problem, one "key: message" per line; "" when consistent.
  std::string validate() const;
  // What the start would refuse about the resolved paths on this machine (a socket path too long for
  // sun_path, or in a directory everyone may write without the sticky bit, or taken by a file that is not a
  // socket; one path for both sockets; a state directory that is not a directory), in the same form.
  std::string check_paths() const;

  // The paths with the environment defaults applied (systemd's STATE_DIRECTORY / RUNTIME_DIRECTORY).
  std::string resolved_state_dir() const;
  std::string resolved_control_socket() const;
  std::string resolved_driver_socket() const;
  // Who may attach as the driver (daemon.driver.user / .group, their defaults applied); false with *why when
  // a name does not resolve.
  bool resolve_driver_peer(uid_t* uid, gid_t* gid, std::string* why) const;
};

// Every key of the daemon section, dotted from "daemon." (documentation and tests).
const std::vector<std::string>& daemon_keys();

struct DaemonOptionsLoad {
  DaemonOptions options;
  std::vector<ConfigError> errors;
  std::map<std::string, ConfigPosition> positions;  // of the daemon keys written ("daemon.state_dir", ...)
  bool ok() const { return errors.empty(); }
};

// Parses config.sections["daemon"] (absent: all defaults) with the config reader: unknown keys, types and
// ranges reported with the file's own line and column.
DaemonOptionsLoad load_daemon_options(const Config& config);

}  // namespace r2r::daemon
