/* The strategy plugin ABI: the one C boundary between the r2r host and a strategy plugin (.so).
 *
 * Hourglass: the host and the plugin may be built by different compilers, standard libraries and versions of
 * r2r, so only C types cross (double* + length, const char* + length, fixed-width integers). No exceptions,
 * no STL, no Eigen. Plugin authors normally do not use this header directly: include "r2r/sdk/strategy.hpp",
 * derive from r2r::sdk::Strategy and write one R2R_EXPORT_STRATEGY line (docs/plugin-guide.md).
 *
 * Protocol, per created strategy (one thread at a time per handle; distinct handles are independent and may
 * be used on different threads at once):
 *   create → { ask → (operate the device) → tell } ... → destroy
 *   - ask is a pure function of the strategy's state: asking twice without a tell returns the same θ̂.
 *   - tell reports the operation that used the point the last ask returned (observation.theta_asked).
 *   - save_state at any point between calls; load_state into a freshly created strategy of the same problem
 *     restores it so that its next ask is bitwise the one the original would have returned.
 * Pointers passed in (problem, observation, state bytes) are valid only for the duration of the call.
 */
#ifndef R2R_SDK_STRATEGY_ABI_H
#define R2R_SDK_STRATEGY_ABI_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A different major is a different ABI: the host refuses the plugin. A higher minor only appends fields at the
 * end of a struct, announced by its struct_size, and never changes what an older minor's fields mean.
 *   1.0  θ1..θ9.
 *   1.1  the extended model (case study §11, θ10 = 1/R_e): r2r_problem and r2r_observation append the θ10 fields
 *        below; ask and best take n = R2R_THETA_SIZE_1_1 (θ1..θ10) when both sides are 1.1 or newer. A 1.0 plugin
 *        keeps working unchanged in a 1.1 host: it is asked with n = 9 and never sees θ10 (the host refuses to
 *        create it for a problem that adapts θ10). A 1.1 plugin in a 1.0 host reads no θ10 field (struct_size).
 *   1.2  the current sensor of the model's measurement chain (docs/model.md "The chain in the model"): r2r_problem
 *        appends the sensor_* fields below, the stages between the coil current and the samples that y2_hat and
 *        the observation's i are seen through. A strategy that models the current itself (ceres) passes its
 *        prediction through them; one that only compares i with y2_hat needs nothing. An older peer reads or
 *        writes none of them: a host of 1.1 or older has no sensor stages (gain 1, no offset, filter or delay). */
#define R2R_STRATEGY_ABI_MAJOR 1u
#define R2R_STRATEGY_API_MINOR 2u

/* The name of the one symbol a plugin exports. */
#define R2R_STRATEGY_ENTRY_POINT "r2r_strategy_plugin_init"

/* θ1..θ9 of the identifiable model (case study §3); θ[j-1] holds θj. The size of the θ arrays inside the structs
 * (fixed since 1.0) and of ask/best's theta_out for a 1.0 peer. */
#define R2R_THETA_SIZE 9u
/* θ1..θ10 (θ10 = 1/R_e of the extended model, §11): ask/best's theta_out between 1.1 peers. */
#define R2R_THETA_SIZE_1_1 10u

#define R2R_ERROR_MESSAGE_SIZE 512u

#if defined(__GNUC__) || defined(__clang__)
#define R2R_STRATEGY_EXPORT __attribute__((visibility("default")))
#else
#define R2R_STRATEGY_EXPORT
#endif

/* Status codes returned by every call (0 = success). Numerical outcomes (a bad cost, a collapsed simplex) are
 * not errors: they are data the strategy handles. An error means the call did not do its job. */
enum {
  R2R_OK = 0,
  R2R_ERR_INVALID_ARGUMENT = 1, /* a null pointer, a wrong length, an inconsistent problem */
  R2R_ERR_INVALID_OPTIONS = 2,  /* create: the strategy's YAML options were rejected */
  R2R_ERR_INVALID_STATE = 3,    /* load_state: foreign, corrupt or incompatible state bytes */
  R2R_ERR_PROTOCOL = 4,         /* calls out of order, e.g. a tell for a point that was not asked */
  R2R_ERR_UNSUPPORTED = 5,      /* the strategy needs something the host/plant does not provide */
  R2R_ERR_IO = 6,               /* save_state: the host's writer refused the bytes */
  R2R_ERR_OUT_OF_MEMORY = 7,
  R2R_ERR_INTERNAL = 8          /* anything else, e.g. an unexpected exception inside the plugin */
};

/* Filled by the plugin when a call fails: code equals the returned status, message is NUL-terminated. */
typedef struct r2r_error {
  int32_t code;
  char message[R2R_ERROR_MESSAGE_SIZE];
} r2r_error;

/* How the stroke is mapped into x1 (case study §4). */
enum { R2R_MAPPING_PAPER = 0, R2R_MAPPING_STOPS = 1 };

/* What the strategy adapts and in which space (case study §7), and the operation geometry a model-based
 * strategy may need (§5). The strategy works on x_j = θ̂_j / θ_nom,j for the adapted components. */
typedef struct r2r_problem {
  uint32_t struct_size;                 /* sizeof(r2r_problem) of the host */
  int32_t mapping;                      /* R2R_MAPPING_PAPER or R2R_MAPPING_STOPS */
  double theta_nominal[R2R_THETA_SIZE]; /* θ_nom,1..9; also the value of every non-adapted component */
  const int32_t* adapted;               /* 1-based θ indices, n_adapted of them, distinct, never 7 (R̂ is measured);
                                           10 (θ10) only from minor 1 on, see theta10_scale */
  size_t n_adapted;
  const double* lower;                  /* n_adapted lower bounds on x_j (default 0.5) */
  const double* upper;                  /* n_adapted upper bounds on x_j (default 2) */
  double initial_step;                  /* initial step in x (Nelder–Mead: x0 + step·e_j), default 0.05 */
  uint64_t seed;                        /* for strategies that draw random numbers; same seed, same run */
  const char* options_yaml;             /* the strategy's own options: a YAML mapping, not NUL-terminated */
  size_t options_yaml_len;              /* 0: no options */
  /* Operation geometry (case study §5), SI units. */
  double t_p;                           /* pre-flux duration, s */
  double T;                             /* motion duration, s */
  double t_f;                           /* window length, s */
  double f_s;                           /* sample rate, Hz */
  double margin;                        /* hold flux margin, 1 */
  double margin_ramp;                   /* duration of the margin ramp, s */
  double u_min;                         /* supply limits, V */
  double u_max;
  double z_min;                         /* nominal stops, m */
  double z_max;
  /* Minor 1: the extended model (§11). θ10 has no usable nominal value to scale by (it is 0 unless an eddy loop
   * is assumed), so the strategy's coordinate for it is x = θ̂10 / theta10_scale, starting at
   * theta10_nominal / theta10_scale with an initial step of theta10_step; its lower/upper bounds are on that x. */
  double theta10_nominal;               /* θ10,nom, S; also its value when not adapted (0: the model of §3) */
  double theta10_scale;                 /* S per unit, > 0 (default 1/(20 R_nom)) */
  double theta10_step;                  /* initial step in x10, units (default 1) */
  /* Minor 2: the current sensor between the coil current î and the samples, applied in this order: the
   * anti-alias filter (none when sensor_cutoff is 0; order 1: one pole at the cutoff; order 2: a pair at the
   * cutoff with quality factor sensor_q; at rest before t_0, the current linear between samples), the gain,
   * a delay of whole and fractional samples (linear between the delayed samples, no current before t_0), the
   * offset. At identity (1, 0, 0, 1, 1/sqrt 2, 0) the samples are the coil current's; all six zero (a host
   * that zero-initialises the struct) means the same. */
  double sensor_gain;                   /* reading / current, 1 */
  double sensor_offset;                 /* added to the reading, A */
  double sensor_cutoff;                 /* f_c of the filter, Hz (0: none) */
  double sensor_q;                      /* second order only: Q */
  double sensor_delay;                  /* samples, >= 0 */
  int32_t sensor_order;                 /* 1 or 2 */
  uint32_t reserved_1_2;                /* 0 */
} r2r_problem;

/* Bits of r2r_observation.flags (macros, not an enum: they are uint32_t, like the field). */
#define R2R_OBS_FALLBACK (UINT32_C(1) << 0)         /* the device was actuated with theta_used != theta_asked */
#define R2R_OBS_ASKED_FEASIBLE (UINT32_C(1) << 1)   /* the flat inversion accepted the asked θ̂ */
#define R2R_OBS_ASKED_IN_BOUNDS (UINT32_C(1) << 2)  /* the asked θ̂ was inside the problem's bounds */
#define R2R_OBS_CLOSED_KNOWN (UINT32_C(1) << 3)     /* the plant measured whether the relay was closed at t_f */
#define R2R_OBS_CLOSED_IN_WINDOW (UINT32_C(1) << 4) /* held closed at t_f (meaningful only with CLOSED_KNOWN) */
#define R2R_OBS_FAILURE (UINT32_C(1) << 5)          /* not closed at the end of the pull-in phase (§6) */
#define R2R_OBS_IMPACT_MEASURED (UINT32_C(1) << 6)  /* the plant has an impact sensor: v_c, v_c_first measured */

/* What happened in one operation, told to the strategy (case study §6, §7).
 *
 * forced_cost: NaN in the normal case: the strategy computes its own cost from the data (cost_im / cost_dm in
 * "r2r/adapt/cost.hpp"). Any other value is the cost of the *asked* point and the strategy must use it as
 * given. The host sets +∞ when the ask failed (out of bounds, infeasible; then FALLBACK is set and i, y2_hat, u
 * describe the operation performed with theta_used, which the strategy must not attribute to the asked point).
 * Test harnesses may pass finite forced costs.
 *
 * v_c, v_c_first: NaN either because the plant has no impact sensor (IMPACT_MEASURED clear) or because no
 * impact happened (IMPACT_MEASURED set): a strategy needing them must tell the two apart. */
typedef struct r2r_observation {
  uint32_t struct_size;               /* sizeof(r2r_observation) of the host */
  uint32_t flags;                     /* R2R_OBS_* bits */
  int64_t operation;                  /* 1-based operation index */
  double theta_asked[R2R_THETA_SIZE]; /* exactly what ask returned */
  double theta_used[R2R_THETA_SIZE];  /* what the device was actuated with (θ7 = R̂ of the previous operation) */
  double forced_cost;                 /* NaN, or the cost the strategy must use for the asked point */
  size_t n;                           /* samples in i, y2_hat, u */
  const double* i;                    /* sampled coil current i_k at t_k = k/f_s, A */
  const double* y2_hat;               /* predicted current of theta_used at t_k, unclipped, A */
  const double* u;                    /* applied (clipped) voltage held over [t_k, t_k+1), V */
  double f_s;                         /* sample rate, Hz */
  double v_c;                         /* largest impact speed of the operation, m/s (NaN: see above) */
  double v_c_first;                   /* first impact speed, m/s */
  double R_hat;                       /* coil resistance measured after the hold, Ω */
  /* Minor 1: θ10 of theta_asked and theta_used (their arrays stop at θ9). */
  double theta10_asked;
  double theta10_used;
} r2r_observation;

typedef struct r2r_strategy_handle r2r_strategy_handle; /* opaque, owned by the plugin */

/* The host's sink for state bytes: save_state calls it zero or more times, in order; the bytes are the
 * concatenation. Returns 0 to accept, nonzero to abort (save_state then fails with R2R_ERR_IO). */
typedef int32_t (*r2r_state_writer)(void* context, const char* bytes, size_t len);

/* The table a plugin returns. Its first two fields keep their place in every ABI major, so that any host can
 * read abi_major before trusting the rest; a newer minor appends fields after load_state. */
typedef struct r2r_strategy_api {
  uint32_t struct_size; /* sizeof(r2r_strategy_api) of the plugin */
  uint32_t abi_major;   /* R2R_STRATEGY_ABI_MAJOR the plugin was built with */
  uint32_t api_minor;   /* R2R_STRATEGY_API_MINOR the plugin was built with */
  const char* id;       /* [a-z][a-z0-9_]*, unique among loaded plugins, e.g. "nelder_mead" */
  const char* version;  /* free text, e.g. "1.0.0" */

  /* Returns a new strategy, or NULL with *error filled (R2R_ERR_INVALID_OPTIONS names the option). */
  r2r_strategy_handle* (*create)(const r2r_problem* problem, r2r_error* error);
  /* Releases everything, stops any private thread. NULL is a no-op. */
  void (*destroy)(r2r_strategy_handle* handle);
  /* Writes the next θ̂ to theta_out: n = R2R_THETA_SIZE (θ1..θ9) from a 1.0 host, R2R_THETA_SIZE_1_1 (θ1..θ10)
   * from a 1.1 host to a 1.1 plugin. */
  int32_t (*ask)(r2r_strategy_handle* handle, double* theta_out, size_t n, r2r_error* error);
  /* Reports the operation performed for the last ask. */
  int32_t (*tell)(r2r_strategy_handle* handle, const r2r_observation* observation, r2r_error* error);
  /* The best θ̂ told so far and its cost (+∞ and θ_nom before any finite cost); n as for ask. */
  int32_t (*best)(r2r_strategy_handle* handle, double* theta_out, size_t n, double* cost_out, r2r_error* error);
  /* Serialises the state through write(context, ...). The bytes are versioned and self-checking. */
  int32_t (*save_state)(r2r_strategy_handle* handle, r2r_state_writer write, void* context, r2r_error* error);
  /* Replaces the state by saved bytes; on failure the strategy is left as it was. */
  int32_t (*load_state)(r2r_strategy_handle* handle, const char* bytes, size_t len, r2r_error* error);
} r2r_strategy_api;

/* The entry point every plugin exports. host_abi_major is the host's R2R_STRATEGY_ABI_MAJOR, for information:
 * a plugin should return its table regardless, so that the host can report what it found. NULL means the
 * plugin cannot run at all. */
typedef const r2r_strategy_api* (*r2r_strategy_plugin_init_fn)(uint32_t host_abi_major);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* R2R_SDK_STRATEGY_ABI_H */
