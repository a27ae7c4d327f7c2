// CRC-32 (IEEE 802.3, the one of zlib, PNG and Ethernet) of the driver protocol's frames and the state file.
#pragma once

#include <cstddef>
#include <cstdint>

namespace r2r::daemon {

// CRC of n bytes at p, continuing from `crc` (0 to start).
std::uint32_t crc32_update(std::uint32_t crc, const void* p, std::size_t n);
inline std::uint32_t crc32_of(const void* p, std::size_t n) { return crc32_update(0, p, n); }

}  // namespace r2r::daemon
