#include "problems.hpp"

#include <charconv>
#include <cmath>
#include <sstream>

namespace r2r::config_detail {

namespace {

// std::to_chars gives the shortest round-trip digits; its exponent "e-03" is shortened to "e-3".
std::string tidy_exponent(std::string s) {
  const auto e = s.find('e');
  if (e == std::string::npos) return s;
  std::string mantissa = s.substr(0, e);
  std::string exponent = s.substr(e + 1);
  std::string sign;
  if (!exponent.empty() && (exponent[0] == '-' || exponent[0] == '+')) {
    if (exponent[0] == '-') sign = "-";
    exponent.erase(0, 1);
  }
  while (exponent.size() > 1 && exponent[0] == '0') exponent.erase(0, 1);
  return mantissa + "e" + sign + exponent;
}

}  // namespace

std::string format_number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[64];
  const double a = std::fabs(x);
  // Plain notation where it is easy to read (0.0181, 48, 100000); scientific for small times and huge counts.
  const bool plain = x == 0.0 || (a >= 1e-2 && a < 1e7);
  const auto r = plain ? std::to_chars(buf, buf + sizeof buf, x, std::chars_format::fixed)
                       : std::to_chars(buf, buf + sizeof buf, x, std::chars_format::scientific);
  return tidy_exponent(std::string(buf, r.ptr));
}

std::string with_unit(std::string_view unit) { return unit.empty() ? std::string() : " " + std::string(unit); }

void Problems::add(std::string_view key, std::string_view message) {
  text_.append(key);
  text_.append(": ");
  text_.append(message);
  text_.push_back('\n');
}

void Problems::add_prefixed(std::string_view prefix, const std::string& lines) {
  std::istringstream in(lines);
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    text_.append(prefix);
    text_.append(line);
    text_.push_back('\n');
  }
}

bool Problems::finite(std::string_view key, double value) {
  if (std::isfinite(value)) return true;
  add(key, "must be a finite number, got " + format_number(value));
  return false;
}

bool Problems::positive(std::string_view key, double value, std::string_view unit) {
  if (!finite(key, value)) return false;
  if (value > 0) return true;
  add(key, "must be > 0" + with_unit(unit) + ", got " + format_number(value));
  return false;
}

bool Problems::non_negative(std::string_view key, double value, std::string_view unit) {
  if (!finite(key, value)) return false;
  if (value >= 0) return true;
  add(key, "must be >= 0" + with_unit(unit) + ", got " + format_number(value));
  return false;
}

bool Problems::in_range(std::string_view key, long long value, long long lo, long long hi) {
  if (value >= lo && value <= hi) return true;
  add(key, "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + std::to_string(value));
  return false;
}

bool Problems::in_interval(std::string_view key, double value, double lo, double hi, std::string_view unit) {
  if (!finite(key, value)) return false;
  if (lo <= value && value <= hi) return true;
  add(key, "must be in [" + format_number(lo) + ", " + format_number(hi) + "]" + with_unit(unit) + ", got " +
               format_number(value));
  return false;
}

}  // namespace r2r::config_detail
