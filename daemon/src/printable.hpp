// Text from a peer (a driver's hello name, its fault messages) made safe for a log line or a terminal: bytes that
// are not printable — C0 controls (ESC, CR, BEL, ...), DEL, C1 controls, bytes that are not UTF-8 — are written
// as \xNN, a backslash as \\. Valid printable UTF-8 passes unchanged. Into a caller's buffer: no allocation
// (the plant thread uses it).
#pragma once

#include <cstddef>
#include <string_view>

namespace r2r::daemon {

// Writes the escaped form of `in` to out[0..cap) (always NUL-terminated when cap > 0; cut at a whole escape when
// it does not fit, then ending in "..."). Returns the length written, without the NUL.
std::size_t printable(std::string_view in, char* out, std::size_t cap);

// A fixed buffer holding printable(in): for passing a sanitised peer text to a printf-style log call.
template <std::size_t N>
struct Printable {
  explicit Printable(std::string_view in) { printable(in, s, N); }
  const char* c_str() const { return s; }
  char s[N];
};

}  // namespace r2r::daemon
