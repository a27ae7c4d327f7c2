/* r2r-example-coil-driver: a complete relay driver on libr2r-driver, in C. Its "hardware" is a simulated coil
 * (R in series with a constant L, no armature: physics only, below); everything else — connection, hello,
 * profiles, captures, the durable spool, replay, heartbeats — is the library's.
 *
 *   r2r-example-coil-driver SOCKET [OPERATIONS [SPOOL_DIR]]
 *
 * Plays OPERATIONS operations (default 10) and exits 0 once all are acknowledged; 3 when r2rd refuses it.
 * With SPOOL_DIR, unacknowledged captures survive the driver's death and are replayed by the next run. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "r2r/driver.h"

/* ---- physics: the coil (what a real driver replaces with its DAQ) ---- */
#define F_S 100e3   /* Hz */
#define SAMPLES 800 /* an 8 ms window: the shipped configs' timeline */
#define COIL_R 50.0 /* Ω */
#define COIL_L 0.08 /* H */

static double coil_i; /* A */

/* Holds u for one sample period from i(t_k) and returns i(t_k+1) (exact for a zero-order hold). */
static double coil_step(double u) {
  const double a = exp(-COIL_R / (COIL_L * F_S));
  coil_i = coil_i * a + (u / COIL_R) * (1.0 - a);
  return coil_i;
}

/* Plays u[], sampling i(t_k⁺) just after each u[k] is applied (no eddy currents: i(t_k⁺) = i(t_k)); applies the
 * pull-in pulse; then R̂ = u_hold / i_ss on the settled current, as docs/driver-protocol.md asks. */
static void play(const r2r_driver_profile* p, double* i, double* R_hat) {
  coil_i = 0.0;
  for (uint32_t k = 0; k < p->samples; ++k) {
    i[k] = coil_i;
    coil_step(p->u[k]);
  }
  if (p->pull_in)
    for (int k = 0; k < (int)(p->pull_in_duration * F_S); ++k) coil_step(p->pull_in_voltage);
  const double u_hold = p->u[p->samples - 1];
  for (int k = 0; k < 20 * (int)(COIL_L / COIL_R * F_S); ++k) coil_step(u_hold); /* 20 τ: settled */
  double sum = 0.0;
  for (int k = 0; k < 64; ++k) sum += coil_step(u_hold);
  *R_hat = u_hold > 0.0 ? u_hold / (sum / 64.0) : NAN;
}

/* ---- the driver ---- */
int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s SOCKET [OPERATIONS [SPOOL_DIR]]\n", argv[0]);
    return 2;
  }
  const long operations = argc > 2 ? strtol(argv[2], NULL, 10) : 10;
  r2r_driver_config c = {0};
  c.struct_size = sizeof c;
  c.socket_path = argv[1];
  c.name = "r2r-example-coil-driver";
  c.spool_dir = argc > 3 ? argv[3] : NULL;
  c.capabilities = 0; /* no impact sensor, no end switch, no flux loop: r2rd reads the current */
  c.power_up_R_hat = COIL_R;
  c.f_s = F_S;
  c.samples = SAMPLES;
  char err[512];
  r2r_driver* d = r2r_driver_open(&c, err, sizeof err);
  if (d == NULL) {
    fprintf(stderr, "r2r-example-coil-driver: %s\n", err);
    return 1;
  }
  static double i[SAMPLES];
  r2r_driver_stats st;
  long played = 0;
  for (;;) {
    r2r_driver_get_stats(d, &st);
    if (st.acknowledged >= operations) break;
    int rc = R2R_DRIVER_OK;
    if (played < operations) {
      r2r_driver_profile p;
      rc = r2r_driver_request(d, &p, 5.0);
      if (rc == R2R_DRIVER_OK) {
        r2r_driver_capture_data cap = {0};
        play(&p, i, &cap.R_hat);
        cap.i = i;
        cap.v_c = cap.v_c_first = NAN;
        rc = r2r_driver_capture(d, &p, &cap);
        if (rc == R2R_DRIVER_OK || rc == R2R_DRIVER_DISCONNECTED) ++played; /* spooled either way */
      }
    } else {
      rc = r2r_driver_poll(d, 0.1); /* the last acks */
      r2r_driver_get_stats(d, &st);
      if (st.unacked > 0 || st.acknowledged >= operations) rc = rc == R2R_DRIVER_REFUSED ? rc : R2R_DRIVER_OK;
      else played = st.acknowledged; /* rejected ones are played again */
    }
    if (rc == R2R_DRIVER_REFUSED || rc == R2R_DRIVER_ERROR) {
      fprintf(stderr, "r2r-example-coil-driver: %s\n", r2r_driver_last_error(d));
      r2r_driver_close(d);
      return rc == R2R_DRIVER_REFUSED ? 3 : 1;
    }
  }
  fprintf(stderr, "r2r-example-coil-driver: %lld acknowledged (%lld duplicates), %lld replayed, %lld reconnects\n",
          (long long)st.acknowledged, (long long)st.duplicates, (long long)st.replayed, (long long)st.reconnects);
  r2r_driver_close(d);
  return 0;
}
