// The saved-state format shared by the first-party strategies: versioned, self-checking text.
//
//   r2r-strategy-state <plugin id> <format version>
//   problem <16 hex digits: fingerprint of the problem and options the state belongs to>
//   <key> <value>...              one line per field; doubles as C99 hex floats (exact round trip)
//   checksum <16 hex digits: FNV-1a 64 of every byte before this line>
//
// Text rather than binary so that a state file can be read when a restart goes wrong; hex floats because a
// restored strategy must ask bitwise what the original would have asked. Foreign (another plugin, another
// format version, another problem) and corrupt (checksum, truncation, syntax) bytes are rejected with a message.
#pragma once

#include <charconv>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "r2r/sdk/strategy.hpp"

namespace r2r::plugins {

// FNV-1a, 64 bit: a checksum against accidental corruption (not against tampering), and problem fingerprints.
class Fnv1a {
 public:
  Fnv1a& bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t k = 0; k < n; ++k) {
      h_ ^= c[k];
      h_ *= 0x100000001b3ULL;
    }
    return *this;
  }
  Fnv1a& text(std::string_view s) {
    const std::uint64_t n = s.size();
    bytes(&n, sizeof n);
    return bytes(s.data(), s.size());
  }
  Fnv1a& integer(std::int64_t v) { return bytes(&v, sizeof v); }
  Fnv1a& number(double v) { return bytes(&v, sizeof v); }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

inline std::string hex64(std::uint64_t v) {
  char buf[17];
  for (int k = 15; k >= 0; --k) {
    buf[k] = "0123456789abcdef"[v & 0xF];
    v >>= 4;
  }
  buf[16] = '\0';
  return buf;
}

inline std::string hex_double(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::hex);
  return std::string(buf, r.ptr);
}

class StateWriter {
 public:
  StateWriter(std::string_view plugin_id, int format_version, std::uint64_t fingerprint) {
    out_ = "r2r-strategy-state " + std::string(plugin_id) + " " + std::to_string(format_version) + "\n";
    out_ += "problem " + hex64(fingerprint) + "\n";
  }
  void integer(std::string_view key, std::int64_t v) { out_ += std::string(key) + " " + std::to_string(v) + "\n"; }
  void number(std::string_view key, double v) { out_ += std::string(key) + " " + hex_double(v) + "\n"; }
  void numbers(std::string_view key, std::span<const double> v) {
    out_ += std::string(key) + " " + std::to_string(v.size());
    for (double x : v) out_ += " " + hex_double(x);
    out_ += "\n";
  }
  std::string finish() const {
    return out_ + "checksum " + hex64(Fnv1a().bytes(out_.data(), out_.size()).value()) + "\n";
  }

 private:
  std::string out_;
};

class StateReader {
 public:
  // Keeps its own copy of the bytes and id: a reader cannot outlive what it reads.
  StateReader(std::string_view input, std::string_view plugin_id, int format_version, std::uint64_t fingerprint)
      : id_(plugin_id), bytes_(input) {
    const std::string_view bytes = bytes_;
    const std::string_view magic = "r2r-strategy-state ";
    if (bytes.substr(0, magic.size()) != magic) fail("not an r2r strategy state");
    const std::size_t eol = bytes.find('\n');
    if (eol == std::string_view::npos) fail("truncated header");
    const std::string header(bytes.substr(magic.size(), eol - magic.size()));
    const std::string expected = std::string(plugin_id) + " " + std::to_string(format_version);
    if (header != expected)
      fail("the state is '" + header.substr(0, 80) + "' (plugin, format version), expected '" + expected + "'");
    const std::size_t tail = bytes.rfind("checksum ");
    if (tail == std::string_view::npos || (tail > 0 && bytes[tail - 1] != '\n'))
      fail("no checksum line (truncated?)");
    const std::string_view sum = bytes.substr(tail + 9);
    if (sum != hex64(Fnv1a().bytes(bytes.data(), tail).value()) + "\n")
      fail("checksum mismatch (the state is corrupt)");
    body_ = bytes.substr(eol + 1, tail - eol - 1);
    const std::string_view problem = next_line("problem");
    if (problem != hex64(fingerprint))
      fail("the state belongs to a different problem (adapted components, nominal θ, bounds, step, seed or "
           "options differ)");
  }

  StateReader(const StateReader&) = delete;  // body_ views bytes_
  StateReader& operator=(const StateReader&) = delete;

  std::int64_t integer(std::string_view key) {
    const std::string_view v = next_line(key);
    std::int64_t out = 0;
    const auto r = std::from_chars(v.data(), v.data() + v.size(), out);
    if (r.ec != std::errc() || r.ptr != v.data() + v.size()) fail("'" + std::string(key) + "' is not an integer");
    return out;
  }

  double number(std::string_view key) {
    const std::string_view v = next_line(key);
    double out = 0;
    if (!parse_double(v, &out)) fail("'" + std::string(key) + "' is not a number");
    return out;
  }

  // A list written by StateWriter::numbers; `expected` checks its length (SIZE_MAX: any).
  std::vector<double> numbers(std::string_view key, std::size_t expected = std::numeric_limits<std::size_t>::max()) {
    std::string_view v = next_line(key);
    const std::string_view count = token(&v);
    std::size_t n = 0;
    const auto r = std::from_chars(count.data(), count.data() + count.size(), n);
    if (r.ec != std::errc() || r.ptr != count.data() + count.size()) fail("'" + std::string(key) + "' has no count");
    if (expected != std::numeric_limits<std::size_t>::max() && n != expected)
      fail("'" + std::string(key) + "' has " + std::to_string(n) + " values, expected " + std::to_string(expected));
    if (n > v.size()) fail("'" + std::string(key) + "' announces more values than there are bytes");
    std::vector<double> out(n);
    for (std::size_t k = 0; k < n; ++k)
      if (!parse_double(token(&v), &out[k])) fail("'" + std::string(key) + "' value " + std::to_string(k) + " is not a number");
    if (!v.empty()) fail("'" + std::string(key) + "' has more values than announced");
    return out;
  }

  // Every field must have been read: leftover lines mean a different layout.
  void finish() const {
    if (!body_.empty()) fail("unexpected content after the last field");
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw sdk::Error(R2R_ERR_INVALID_STATE, id_ + " state rejected: " + what);
  }

 private:
  std::string_view next_line(std::string_view key) {
    const std::size_t eol = body_.find('\n');
    if (eol == std::string_view::npos) fail("missing field '" + std::string(key) + "'");
    std::string_view line = body_.substr(0, eol);
    body_.remove_prefix(eol + 1);
    if (line.substr(0, key.size()) != key || line.size() < key.size() + 1 || line[key.size()] != ' ')
      fail("expected field '" + std::string(key) + "', found '" + std::string(line.substr(0, 40)) + "'");
    return line.substr(key.size() + 1);
  }

  static std::string_view token(std::string_view* v) {
    const std::size_t sp = v->find(' ');
    const std::string_view t = v->substr(0, sp);
    v->remove_prefix(sp == std::string_view::npos ? v->size() : sp + 1);
    return t;
  }

  static bool parse_double(std::string_view s, double* out) {
    const bool neg = !s.empty() && s.front() == '-';
    const std::string_view body = neg ? s.substr(1) : s;
    if (body == "inf") {
      *out = neg ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
      return true;
    }
    if (body == "nan") {
      *out = std::numeric_limits<double>::quiet_NaN();
      return true;
    }
    const auto r = std::from_chars(s.data(), s.data() + s.size(), *out, std::chars_format::hex);
    return r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty();
  }

  std::string id_;
  std::string bytes_;
  std::string_view body_;  // the fields not read yet, a view into bytes_
};

}  // namespace r2r::plugins
