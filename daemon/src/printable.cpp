#include "printable.hpp"

#include <cstring>

namespace r2r::daemon {

namespace {

// Length of the valid UTF-8 sequence at in[k] that encodes a printable code point (not C1, not a surrogate, not
// overlong), else 0.
std::size_t utf8_printable(std::string_view in, std::size_t k) {
  const auto b = [&](std::size_t j) { return static_cast<unsigned char>(in[j]); };
  const unsigned char c = b(k);
  std::size_t n = 0;
  unsigned cp = 0;
  if (c >= 0xc2 && c <= 0xdf) n = 2, cp = c & 0x1fu;
  else if (c >= 0xe0 && c <= 0xef) n = 3, cp = c & 0x0fu;
  else if (c >= 0xf0 && c <= 0xf4) n = 4, cp = c & 0x07u;
  else return 0;
  if (k + n > in.size()) return 0;
  for (std::size_t j = 1; j < n; ++j) {
    if ((b(k + j) & 0xc0u) != 0x80u) return 0;
    cp = (cp << 6) | (b(k + j) & 0x3fu);
  }
  if ((n == 3 && cp < 0x800) || (n == 4 && (cp < 0x10000 || cp > 0x10ffff))) return 0;  // overlong, beyond
  if (cp >= 0xd800 && cp <= 0xdfff) return 0;                                            // surrogates
  if (cp >= 0x80 && cp <= 0x9f) return 0;                                                // C1 controls (CSI ...)
  return n;
}

}  // namespace

std::size_t printable(std::string_view in, char* out, std::size_t cap) {
  if (cap == 0) return 0;
  static constexpr char kHex[] = "0123456789abcdef";
  constexpr std::size_t kCut = 3;  // room kept for "..."
  std::size_t w = 0;
  bool cut = false;
  for (std::size_t k = 0; k < in.size();) {
    const auto c = static_cast<unsigned char>(in[k]);
    char esc[4];
    const char* piece = nullptr;
    std::size_t len = 0, consumed = 1;
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      piece = in.data() + k, len = 1;
    } else if (c == '\\') {
      piece = "\\\\", len = 2;
    } else if (std::size_t n = c >= 0x80 ? utf8_printable(in, k) : 0; n > 0) {
      piece = in.data() + k, len = n, consumed = n;
    } else {
      esc[0] = '\\', esc[1] = 'x', esc[2] = kHex[c >> 4], esc[3] = kHex[c & 0xf];
      piece = esc, len = 4;
    }
    if (w + len + 1 > cap || (k + consumed < in.size() && w + len + kCut + 1 > cap)) {
      cut = true;
      break;
    }
    std::memcpy(out + w, piece, len);
    w += len;
    k += consumed;
  }
  if (cut && w + kCut + 1 <= cap) {
    std::memcpy(out + w, "...", kCut);
    w += kCut;
  }
  out[w] = '\0';
  return w;
}

}  // namespace r2r::daemon
