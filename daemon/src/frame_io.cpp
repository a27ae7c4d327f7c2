#include "frame_io.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "crc32.hpp"

namespace r2r::daemon::proto {

const char* to_string(FrameError e) {
  switch (e) {
    case FrameError::none: return "none";
    case FrameError::bad_magic: return "bad magic (not an r2r driver protocol frame)";
    case FrameError::too_long: return "declared payload too long";
    case FrameError::bad_crc: return "CRC mismatch";
  }
  return "unknown";
}

namespace {
std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}
}  // namespace

FrameReader::FrameReader(std::size_t max_payload)
    : buf_(2 * (kHeaderBytes + max_payload + kTrailerBytes)), max_payload_(max_payload) {}

void FrameReader::compact() {
  if (begin_ == 0) return;
  std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
  end_ -= begin_;
  begin_ = 0;
}

FrameReader::Read FrameReader::read_from(int fd) {
  if (buf_.size() - end_ < 4096) compact();
  if (end_ == buf_.size()) return Read::data;  // full: the caller must drain frames first
  const ssize_t n = ::read(fd, buf_.data() + end_, buf_.size() - end_);
  if (n > 0) {
    end_ += static_cast<std::size_t>(n);
    return Read::data;
  }
  if (n == 0) return Read::closed;
  if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return Read::would_block;
  return errno == ECONNRESET ? Read::closed : Read::error;
}

bool FrameReader::feed(std::span<const std::uint8_t> bytes) {
  compact();
  if (buf_.size() - end_ < bytes.size()) return false;
  std::memcpy(buf_.data() + end_, bytes.data(), bytes.size());
  end_ += bytes.size();
  return true;
}

bool FrameReader::next(Frame* out, FrameError* error) {
  *error = FrameError::none;
  const std::size_t have = end_ - begin_;
  if (have < kHeaderBytes) return false;
  const std::uint8_t* h = buf_.data() + begin_;
  if (le32(h) != kMagic) return *error = FrameError::bad_magic, false;
  const std::uint32_t length = le32(h + 8);
  if (length > max_payload_) return *error = FrameError::too_long, false;
  const std::size_t total = kHeaderBytes + length + kTrailerBytes;
  if (have < total) return false;
  const std::uint32_t stored = le32(h + kHeaderBytes + length);
  if (crc32_of(h, kHeaderBytes + length) != stored) return *error = FrameError::bad_crc, false;
  out->type = static_cast<std::uint16_t>(h[4] | h[5] << 8);
  out->payload = {h + kHeaderBytes, length};
  begin_ += total;
  return true;
}

std::int64_t monotonic_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
std::int64_t monotonic_ms() { return monotonic_ns() / 1'000'000; }

bool send_frame(int fd, std::span<const std::uint8_t> frame, std::int64_t deadline_ms) {
  if (frame.empty()) return errno = EINVAL, false;
  std::size_t sent = 0;
  while (sent < frame.size()) {
    const ssize_t n = ::send(fd, frame.data() + sent, frame.size() - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      const std::int64_t left = deadline_ms - monotonic_ms();
      if (left <= 0) return errno = ETIMEDOUT, false;
      pollfd p{fd, POLLOUT, 0};
      if (::poll(&p, 1, static_cast<int>(left)) < 0 && errno != EINTR) return false;
      continue;
    }
    return false;
  }
  return true;
}

}  // namespace r2r::daemon::proto
