// Frames of the driver protocol over a non-blocking stream socket: a reader that reassembles frames from
// whatever read() returns, and a writer that sends a whole frame before a deadline. Both use buffers sized
// once; neither allocates, locks or logs, so the daemon's plant thread uses them on its path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "driver_protocol.hpp"

namespace r2r::daemon::proto {

enum class FrameError {
  none,
  bad_magic,    // the stream is not this protocol, or framing was lost
  too_long,     // declared payload beyond the limit
  bad_crc,      // corrupted in transit (or a broken sender)
};
const char* to_string(FrameError e);

// Move-only (owns its buffer).
class FrameReader {
 public:
  explicit FrameReader(std::size_t max_payload = kMaxPayload);
  FrameReader(FrameReader&&) = default;
  FrameReader& operator=(FrameReader&&) = default;
  FrameReader(const FrameReader&) = delete;
  FrameReader& operator=(const FrameReader&) = delete;

  enum class Read { data, would_block, closed, error };
  // One read() from fd into the buffer. `error` leaves errno set.
  Read read_from(int fd);
  // The next complete frame, if one is buffered. The frame's payload stays valid until the next call to
  // next() or read_from(). On a framing error returns false with *error set; the stream cannot be resynced.
  bool next(Frame* out, FrameError* error);
  // Bytes buffered that are not yet a whole frame (a peer that stops mid-frame leaves some).
  std::size_t pending() const { return end_ - begin_; }
  void clear() { begin_ = end_ = 0; }
  // Feeds bytes directly (tests, and readers that do their own I/O).
  bool feed(std::span<const std::uint8_t> bytes);

 private:
  void compact();
  std::vector<std::uint8_t> buf_;
  std::size_t max_payload_;
  std::size_t begin_ = 0, end_ = 0;
};

// Sends all of `frame` on a non-blocking socket, waiting (poll) at most until `deadline_ms` of CLOCK_MONOTONIC.
// False on a closed peer, an error or the deadline (errno: EPIPE, ..., ETIMEDOUT).
bool send_frame(int fd, std::span<const std::uint8_t> frame, std::int64_t deadline_ms);

// CLOCK_MONOTONIC in milliseconds and nanoseconds (no allocation; used for deadlines and heartbeats).
std::int64_t monotonic_ms();
std::int64_t monotonic_ns();

}  // namespace r2r::daemon::proto
