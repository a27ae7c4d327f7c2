/* r2r-driver-overhead: what libr2r-driver itself costs per operation, against a running r2rd.
 *
 *   r2r-driver-overhead SOCKET OPERATIONS [SPOOL_DIR]
 *
 * For each operation it times r2r_driver_request() + r2r_driver_capture() twice: the calling thread's CPU time
 * (CLOCK_THREAD_CPUTIME_ID: the library's own work, without the time spent waiting for r2rd) and the wall time
 * (including r2rd's answer and, with SPOOL_DIR, the spool's fdatasync). Prints p50 and p99 of both, in µs.
 * The captures are a constant current (closed, sensed): r2rd stores them as any. Results in docs/performance.md. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "r2r/driver.h"

static double now_us(clockid_t c) {
  struct timespec t;
  clock_gettime(c, &t);
  return (double)t.tv_sec * 1e6 + (double)t.tv_nsec / 1e3;
}

static int by_value(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

static double quantile(double* v, int n, double q) {
  qsort(v, (size_t)n, sizeof *v, by_value);
  return v[(int)(q * (n - 1))];
}

int main(int argc, char** argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s SOCKET OPERATIONS [SPOOL_DIR]\n", argv[0]);
    return 2;
  }
  const int n = atoi(argv[2]);
  r2r_driver_config c = {0};
  c.struct_size = sizeof c;
  c.socket_path = argv[1];
  c.name = "r2r-driver-overhead";
  c.spool_dir = argc > 3 ? argv[3] : NULL;
  c.capabilities = R2R_DRIVER_SENSES_CLOSED;
  c.power_up_R_hat = 50.0;
  c.f_s = 100e3;
  c.samples = 800;
  char err[512];
  r2r_driver* d = r2r_driver_open(&c, err, sizeof err);
  if (d == NULL || n < 1) {
    fprintf(stderr, "r2r-driver-overhead: %s\n", d == NULL ? err : "OPERATIONS must be at least 1");
    return 1;
  }
  static double i[800];
  for (int k = 0; k < 800; ++k) i[k] = 0.3;
  double* cpu = calloc((size_t)n, sizeof *cpu);
  double* wall = calloc((size_t)n, sizeof *wall);
  r2r_driver_capture_data cap = {0};
  cap.flags = R2R_CAPTURE_CLOSED_KNOWN | R2R_CAPTURE_CLOSED | R2R_CAPTURE_FAILURE_KNOWN;
  cap.R_hat = 50.0;
  cap.v_c = cap.v_c_first = NAN;
  cap.i = i;
  for (int k = 0; k < n;) {
    r2r_driver_stats st;
    r2r_driver_get_stats(d, &st);
    if (st.unacked > 0) { /* the ack first: each operation starts from the same state */
      r2r_driver_poll(d, 0.001);
      continue;
    }
    r2r_driver_profile p;
    const double c0 = now_us(CLOCK_THREAD_CPUTIME_ID), w0 = now_us(CLOCK_MONOTONIC);
    int rc = r2r_driver_request(d, &p, 10.0);
    if (rc == R2R_DRIVER_OK) rc = r2r_driver_capture(d, &p, &cap);
    const double c1 = now_us(CLOCK_THREAD_CPUTIME_ID), w1 = now_us(CLOCK_MONOTONIC);
    if (rc == R2R_DRIVER_REFUSED || rc == R2R_DRIVER_ERROR) {
      fprintf(stderr, "r2r-driver-overhead: %s\n", r2r_driver_last_error(d));
      return 1;
    }
    if (rc != R2R_DRIVER_OK) continue;
    cpu[k] = c1 - c0;
    wall[k] = w1 - w0;
    ++k;
  }
  printf("operations %d  library CPU per request+capture: p50 %.1f us  p99 %.1f us  |  wall (with r2rd%s): p50 %.1f us"
         "  p99 %.1f us\n",
         n, quantile(cpu, n, 0.5), quantile(cpu, n, 0.99), c.spool_dir ? " and the spool" : "",
         quantile(wall, n, 0.5), quantile(wall, n, 0.99));
  r2r_driver_close(d);
  free(cpu);
  free(wall);
  return 0;
}
