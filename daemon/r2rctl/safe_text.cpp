#include "safe_text.hpp"

#include <algorithm>
#include <cstdio>

namespace r2r::ctl {

std::string safe_text(std::string_view text, std::size_t max) {
  std::string out;
  out.reserve(std::min(text.size(), max));
  auto escape = [&out](unsigned char c) {
    char b[8];
    std::snprintf(b, sizeof b, "\\x%02x", c);
    out += b;
  };
  for (std::size_t i = 0; i < text.size() && out.size() < max;) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7f) {
      escape(c);
      ++i;
      continue;
    }
    if (c < 0x80) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    // A whole, valid UTF-8 sequence (no overlongs, surrogates or C1 controls) is kept; anything else escaped.
    std::size_t n = c >= 0xf0 && c <= 0xf4 ? 4 : c >= 0xe0 ? 3 : c >= 0xc2 && c <= 0xdf ? 2 : 0;
    bool ok = n > 0 && i + n <= text.size();
    for (std::size_t k = 1; ok && k < n; ++k) ok = (static_cast<unsigned char>(text[i + k]) & 0xc0) == 0x80;
    if (ok) {
      const auto c1 = static_cast<unsigned char>(text[i + 1]);
      if (n == 2 && c == 0xc2 && c1 < 0xa0) ok = false;                 // U+0080..U+009F: C1 controls
      if (n == 3 && c == 0xe0 && c1 < 0xa0) ok = false;                 // overlong
      if (n == 3 && c == 0xed && c1 >= 0xa0) ok = false;                // surrogates
      if (n == 4 && c == 0xf0 && c1 < 0x90) ok = false;                 // overlong
      if (n == 4 && c == 0xf4 && c1 >= 0x90) ok = false;                // above U+10FFFF
    }
    if (!ok) {
      escape(c);
      ++i;
      continue;
    }
    out.append(text.substr(i, n));
    i += n;
  }
  if (out.size() >= max && text.size() > max) out += "...";
  return out;
}

}  // namespace r2r::ctl
