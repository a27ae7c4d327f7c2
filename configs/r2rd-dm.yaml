# r2rd's shipped config: the built-in simulated relay playing Monte Carlo device 3 of seed 1 (a non-nominal
# device, §8) under the `stops` mapping (§4). configs/r2rd.yaml runs R2R-IM (nelder_mead), configs/r2rd-dm.yaml
# R2R-DM (r2r_dm); the two files differ only in strategy.id. Installed as /etc/r2r/r2rd.yaml.
# Core sections: docs/config.md. The daemon section: docs/daemon.md (installed: /usr/share/doc/r2r/config.md
# and daemon.md; the example configs in /usr/share/doc/r2r/examples). Unknown keys are errors (file:line).

device:
  seed: 1                  # S of §8
  index: 3                 # device i of that seed: ρ off nominal by up to ±5 %

mapping: stops             # θ8, θ9 adapted too: with every θ̂ right, z follows z_ref

strategy:
  id: r2r_dm               # R2R-DM: J = v_c, the largest impact speed (options: {impact: first})
  bounds: [0.5, 2.0]       # x_j = θ̂_j / θ_nom,j
  initial_step: 0.05

daemon:
  plant: sim               # sim: the built-in simulated relay | socket: a relay driver process
  # state_dir: /var/lib/r2rd          # default: $STATE_DIRECTORY (systemd), else /var/lib/r2rd
  control:
    # socket: /run/r2rd/control.sock  # default: $RUNTIME_DIRECTORY/control.sock, else /run/r2rd/control.sock
    # group: r2r                      # group of the sockets (may call every method); default: the daemon's own group
    mode: 0660             # 0666: every local user may read (status, params, history, subscribe), only the group changes
    max_line: 65536        # bytes of one request line
    max_clients: 16
    max_subscribers: 8
    max_pending: 16        # requests of one connection waiting for their reply (operate, reset)
    event_queue: 256       # events queued per subscriber; older ones are dropped (counted), never blocking
    idle_timeout: 30       # s: a client that neither sends nor reads (and is not subscribed) is closed
  sim:
    trigger: periodic      # periodic | manual (only `r2rctl operate`) | continuous (back to back)
    rate: 20               # operations per second (periodic)
  driver:
    # socket: /run/r2rd/driver.sock   # default: driver.sock next to the control socket
    capture_timeout: 1.0   # s from sending a profile to the end of its capture
    idle_timeout: 30.0     # s of silence after which the driver is considered gone
    heartbeat_interval: 1.0  # s, announced to the driver (it sends heartbeats when idle)
    pull_in: always        # ask the driver for the rated-voltage pulse after every window | never
    max_unacked: 4         # captures a driver may hold unacknowledged
    max_impact_speed: 10.0 # m/s: a measured impact speed beyond this (or negative) is not physics: rejected
    # user: r2r-driver                # the driver's peer must be this user (default: the daemon's own) ...
    # group: r2r                      # ... or in this group (default: the sockets' group, daemon.control.group)
  adaptation:
    budget: 0.001          # s from a capture to the next profile: a strategy that has not answered by then is
                           # late, and the next operation plays the best θ̂ so far (not told; its answer serves a later one)
  safety:
    max_consecutive_failures: 50  # not closed in the window this many times in a row: safe profile + alarm
                                  # (learning from θ_nom misses the window up to ~30 times in a row, docs/daemon.md)
    R_hat_factor: 2.0             # a capture's R̂ beyond power-up R̂ ×/÷ this is implausible: the previous is kept
    R_hat_tolerance: 0.05         # a capture's R̂ off the capture's own u_hold / i_inf by more (+ noise): disputed
    stop_timeout: 5.0             # s a stop waits for a strategy call still running before abandoning it
  history:
    segment_operations: 10000     # records per history file
    keep_segments: 10             # history files kept (the oldest are deleted)
    memory: 1000                  # records kept in memory (history, status)
  persist:
    fsync: true            # false only on throw-away directories (tests)
  realtime:
    enabled: false         # SCHED_FIFO + mlockall for the plant thread (see systemd/r2rd.service)
    priority: 50
    required: false        # true: refuse to start when the system refuses real time
  watchdog:
    heartbeat_timeout: 5.0 # s: WATCHDOG=1 only while the plant thread's heartbeat is this fresh
  log:
    operations: auto       # one log line per operation: true | false | auto (not when stderr is the journal)
    level: info
