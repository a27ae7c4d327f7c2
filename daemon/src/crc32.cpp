#include "crc32.hpp"

#include <zlib.h>

namespace r2r::daemon {

std::uint32_t crc32_update(std::uint32_t crc, const void* p, std::size_t n) {
  // zlib's crc32 takes uInt lengths: feed large buffers in pieces.
  const auto* bytes = static_cast<const Bytef*>(p);
  uLong c = crc;
  while (n > 0) {
    const uInt chunk = n > (1u << 30) ? (1u << 30) : static_cast<uInt>(n);
    c = ::crc32(c, bytes, chunk);
    bytes += chunk;
    n -= chunk;
  }
  return static_cast<std::uint32_t>(c);
}

}  // namespace r2r::daemon
