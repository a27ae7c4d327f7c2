/* libr2r-driver: the relay driver side of r2rd's driver protocol (docs/driver-protocol.md) as a C library.
 *
 * A relay driver owns the coil driver, the DAQ and the relay's switching signal; this library does everything
 * else: it connects to r2rd's driver socket (and reconnects), says hello with the driver's capabilities, checks
 * the welcome, asks for profiles, sends captures, keeps every capture in a durable spool until r2rd
 * acknowledges it and replays the spool after every (re)connection, answers heartbeats, and reports r2rd's
 * faults and acks. The driver's own code is the physics: play u[] (or run its flux loop), sample i[], measure
 * R̂ on a settled current.
 *
 * The real-time path is r2r_driver_request() → play → r2r_driver_capture(): neither allocates (every buffer is
 * sized at r2r_driver_open() for the window of the config) and neither blocks longer than
 * r2r_driver_config.io_timeout beyond the caller's own timeout. A poll interface: the caller's loop calls
 * r2r_driver_request() when the relay is about to switch and r2r_driver_poll() when idle (acks, heartbeats).
 *
 * Not thread-safe: one thread per r2r_driver. Every function returns an R2R_DRIVER_* status; the message of
 * the last error is r2r_driver_last_error().
 */
#ifndef R2R_DRIVER_H
#define R2R_DRIVER_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define R2R_DRIVER_EXPORT __attribute__((visibility("default")))

/* Status codes. */
#define R2R_DRIVER_OK 0
#define R2R_DRIVER_TIMEOUT 1       /* nothing within the timeout (not an error; call again) */
#define R2R_DRIVER_DISCONNECTED 2  /* the connection was lost; the next call reconnects and replays the spool */
#define R2R_DRIVER_REFUSED 3       /* r2rd refused this driver for good (version, capability, implausible hello,
                                      another window): see r2r_driver_last_error() */
#define R2R_DRIVER_SHUTTING_DOWN 4 /* r2rd is stopping: no new profiles */
#define R2R_DRIVER_ERROR 5         /* bad argument, spool failure, ...: see r2r_driver_last_error() */
#define R2R_DRIVER_FULL 6          /* max_unacked captures wait for their acks: poll, then ask again */

/* Capabilities (r2r_driver_config.capabilities): the hello's flags. */
#define R2R_DRIVER_IMPACT_SENSOR (UINT32_C(1) << 0) /* measures impact speeds (v_c, v_c_first) */
#define R2R_DRIVER_SENSES_CLOSED (UINT32_C(1) << 1) /* senses whether the armature closed */
#define R2R_DRIVER_TRACKS_FLUX (UINT32_C(1) << 2)   /* runs a flux loop: can play flux profiles */

/* Capture flags (r2r_driver_capture_data.flags), as on the wire. */
#define R2R_CAPTURE_IMPACT_MEASURED (UINT32_C(1) << 0)
#define R2R_CAPTURE_CLOSED_KNOWN (UINT32_C(1) << 1)
#define R2R_CAPTURE_CLOSED (UINT32_C(1) << 2)
#define R2R_CAPTURE_PULL_IN_APPLIED (UINT32_C(1) << 3)
#define R2R_CAPTURE_FAILURE_KNOWN (UINT32_C(1) << 4)
#define R2R_CAPTURE_FAILURE (UINT32_C(1) << 5)
/* R2R_CAPTURE_APPLIED_VOLTAGE (bit 6) is set by the library when u is given. */

typedef struct r2r_driver r2r_driver;

/* What the driver knows of its own measurement chain (docs/driver-protocol.md, "The driver's chain"): a
   datasheet or calibration value, or NaN when not known. r2rd's model uses each known value where its config
   does not set model.chain.* itself; a value outside model.chain's ranges gets the hello refused (implausible). */
typedef struct r2r_driver_chain {
  double sensor_gain;    /* current sensor: reading / current, 1 */
  double sensor_offset;  /* reading at zero current, A */
  double sensor_cutoff;  /* anti-alias filter's f_c, Hz (0: none) */
  double sensor_order;   /* its order: 1 or 2 */
  double sensor_q;       /* second order: its quality factor Q */
  double sensor_delay;   /* samples between a current and its reading, whole and fractional */
  double driver_gain;    /* bridge: coil voltage / command, 1 */
  double driver_drop;    /* V_d, the drop in the direction of the coil current, V */
  double driver_lag;     /* tau_u of the output's first-order lag, s (0: none) */
} r2r_driver_chain;

typedef struct r2r_driver_config {
  uint32_t struct_size;     /* sizeof(r2r_driver_config): later versions append fields */
  const char* socket_path;  /* r2rd's driver socket (daemon.driver.socket) */
  const char* name;         /* e.g. "lab-daq 1.2" (at most 1024 bytes are sent) */
  const char* spool_dir;    /* an existing directory for the durable spool; NULL: kept in memory only (lost
                               when the driver dies) */
  uint32_t capabilities;    /* R2R_DRIVER_* bits */
  double power_up_R_hat;    /* Ω, measured at power-up on a settled current, or NaN */
  double f_s;               /* Hz, the driver's sample rate: a welcome with another is refused */
  uint32_t samples;         /* samples per window: a welcome with another is refused */
  double reconnect_delay;   /* s between connection attempts (0: 0.2) */
  double io_timeout;        /* s, the longest a write to r2rd may block (0: 1.0) */
  double welcome_timeout;   /* s to wait for the welcome before reconnecting (0: 60) */
  /* Appended (a struct_size that ends before it: NULL). */
  const r2r_driver_chain* chain; /* what the driver knows of its chain, sent in the hello; NULL: nothing */
} r2r_driver_config;

/* What the welcome said. */
typedef struct r2r_driver_welcome {
  int64_t last_durable;
  uint32_t max_unacked;
  double capture_timeout, heartbeat_interval; /* s */
  int flux_actuation;                         /* r2rd serves flux profiles */
  int pull_in_follows;                        /* a pull-in request follows every profile */
  int has_limits;                             /* the five limits below are r2rd's (else NaN) */
  double u_min, u_max;                        /* V, the supply rails */
  double pull_in_voltage, pull_in_duration;   /* V, s */
  double max_impact_speed;                    /* m/s */
} r2r_driver_welcome;

/* One operation to play. The arrays stay valid until the next call on the r2r_driver. */
typedef struct r2r_driver_profile {
  int64_t operation;
  uint32_t samples;
  uint32_t profile_crc;
  int flux;                         /* a flux profile: u is the feedforward, x3_ref and R_hat are given */
  const double* u;                  /* V over [t_k, t_k+1) */
  const double* x3_ref;             /* Wb at t_k (flux only, else NULL) */
  double R_hat;                     /* Ω to integrate λ̂ with (flux only, else NaN) */
  int pull_in;                      /* apply pull_in_voltage for pull_in_duration after the window */
  double pull_in_voltage, pull_in_duration;
} r2r_driver_profile;

/* What the driver measured. */
typedef struct r2r_driver_capture_data {
  uint32_t flags;      /* R2R_CAPTURE_* */
  double R_hat;        /* Ω, u_hold / i_ss on a settled current, or NaN */
  double v_c;          /* m/s: largest impact speed of the operation (window and pull-in), NaN: none */
  double v_c_first;    /* m/s: the first */
  const double* i;     /* A, i(t_k⁺) just after u[k] was applied; `samples` of them */
  const double* u;     /* flux: the voltage the loop applied over [t_k, t_k+1) (NULL otherwise) */
  uint32_t clipped;    /* flux: samples whose command hit a rail */
} r2r_driver_capture_data;

typedef struct r2r_driver_stats {
  int64_t acknowledged, duplicates, rejected, replayed, reconnects, faults_received;
  int64_t unacked;     /* captures spooled and not yet acknowledged */
} r2r_driver_stats;

/* Creates a driver (no connection yet; the first call connects). Loads the spool of a previous run. NULL on a
 * bad config or an unreadable spool, with the reason in err[0..err_size). */
R2R_DRIVER_EXPORT r2r_driver* r2r_driver_open(const r2r_driver_config* config, char* err, size_t err_size);
R2R_DRIVER_EXPORT void r2r_driver_close(r2r_driver* d);

/* Connects if needed (hello, welcome, replay of the spool) and asks for the next profile; waits at most
 * timeout_s for it. R2R_DRIVER_OK with *out filled; R2R_DRIVER_FULL when max_unacked captures wait. */
R2R_DRIVER_EXPORT int r2r_driver_request(r2r_driver* d, r2r_driver_profile* out, double timeout_s);

/* Spools (durably, when spool_dir is set: written and fdatasync'ed before it is sent) and sends the capture of
 * `profile`. A capture that cannot be sent now stays in the spool and is replayed after the reconnect. */
R2R_DRIVER_EXPORT int r2r_driver_capture(r2r_driver* d, const r2r_driver_profile* profile,
                                         const r2r_driver_capture_data* c);

/* Reports a driver-side problem with that operation (fault `driver`): r2rd serves it again. */
R2R_DRIVER_EXPORT int r2r_driver_fault(r2r_driver* d, int64_t operation, const char* message);

/* Handles what r2rd sent (acks, heartbeats, faults) for up to timeout_s, and sends a heartbeat when idle for the
 * welcome's heartbeat_interval; returns as soon as an ack freed a place in the spool (so a driver waiting for
 * room asks for its next profile at once). Connects (and replays) if needed. */
R2R_DRIVER_EXPORT int r2r_driver_poll(r2r_driver* d, double timeout_s);

/* The welcome of the current connection; R2R_DRIVER_DISCONNECTED before the first. */
R2R_DRIVER_EXPORT int r2r_driver_get_welcome(const r2r_driver* d, r2r_driver_welcome* out);
R2R_DRIVER_EXPORT void r2r_driver_get_stats(const r2r_driver* d, r2r_driver_stats* out);
/* The message of the last error or refusal ("" if none); valid until the next call. */
R2R_DRIVER_EXPORT const char* r2r_driver_last_error(const r2r_driver* d);
/* The library's version, "MAJOR.MINOR.PATCH". */
R2R_DRIVER_EXPORT const char* r2r_driver_version(void);

#ifdef __cplusplus
}
#endif

#endif /* R2R_DRIVER_H */
