/* libr2r-driver's test-only hooks: what r2r-fake-driver needs to break the protocol on purpose (its fault
 * injection) and to tell r2rd's refusals apart. Not installed and not part of the library's interface
 * (include/r2r/driver.h); a driver must not use them. A library without hooks set pays one null-pointer test
 * per capture sent and per frame of r2rd's it reads.
 */
#ifndef R2R_DRIVER_TEST_HOOKS_H
#define R2R_DRIVER_TEST_HOOKS_H

#include "r2r/driver.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What to do with a capture's first send (its replays are the spooled bytes, unchanged). */
#define R2R_DRIVER_TEST_SEND 0            /* send `frame` (the hook may point it at other bytes) */
#define R2R_DRIVER_TEST_SEND_TWICE 1      /* send it, then send it again */
#define R2R_DRIVER_TEST_SEND_THEN_DROP 2  /* send it, then close the connection (the capture stays spooled) */

typedef struct r2r_driver_test_send {
  int64_t operation;
  const uint8_t* frame; /* in: the capture frame as spooled; out: the bytes to send instead (kept valid by the
                           hook until it is called again) */
  size_t size;
  int action;           /* out: R2R_DRIVER_TEST_* (in: R2R_DRIVER_TEST_SEND) */
} r2r_driver_test_send;

typedef struct r2r_driver_test_hooks {
  uint32_t hello_version; /* the protocol version the hello says (0: the library's) */
  /* Before a capture's first send. */
  void (*before_capture_send)(void* ctx, r2r_driver_test_send* s);
  /* Every fault r2rd sends; in_hello: in answer to the hello (a refusal) rather than during the session. */
  void (*on_fault)(void* ctx, uint32_t code, int64_t operation, const char* message, size_t message_size,
                   int in_hello);
  /* Every ack of a capture the spool held (status: 0 durable, 1 duplicate, 2 rejected). */
  void (*on_ack)(void* ctx, int64_t operation, uint32_t status, const char* reason, size_t reason_size);
  void* ctx;
} r2r_driver_test_hooks;

/* Sets (NULL: clears) the hooks; they are copied. */
R2R_DRIVER_EXPORT int r2r_driver_test_set_hooks(r2r_driver* d, const r2r_driver_test_hooks* hooks);

/* Reads and drops whatever r2rd sends, sending nothing (no heartbeat), until r2rd closes the connection or max_s
 * pass; then drops the connection (the next call reconnects and replays the spool). R2R_DRIVER_OK if r2rd
 * closed it, R2R_DRIVER_TIMEOUT if not, R2R_DRIVER_DISCONNECTED when there was no connection. */
R2R_DRIVER_EXPORT int r2r_driver_test_wait_for_close(r2r_driver* d, double max_s);

#ifdef __cplusplus
}
#endif

#endif /* R2R_DRIVER_TEST_HOOKS_H */
