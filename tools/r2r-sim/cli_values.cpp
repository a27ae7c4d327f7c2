#include "cli_values.hpp"

#include <charconv>
#include <cstdio>
#include <cmath>
#include <system_error>

namespace r2r::sim {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::string join_sizes(const std::vector<std::size_t>& sizes) {
  std::string s;
  for (std::size_t j = 0; j < sizes.size(); ++j) {
    if (j > 0) s += j + 1 == sizes.size() ? " or " : ", ";
    s += std::to_string(sizes[j]);
  }
  return s;
}

}  // namespace

bool parse_number(const std::string& text, double* out) {
  const std::string t = trim(text);
  const char* first = t.data();
  const char* last = t.data() + t.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  double x = 0;
  const auto [ptr, ec] = std::from_chars(first, last, x, std::chars_format::general);
  if (ec != std::errc() || ptr != last || !std::isfinite(x)) return false;
  *out = x;
  return true;
}

bool parse_uint64(const std::string& text, std::uint64_t* out) {
  const std::string t = trim(text);
  if (t.empty()) return false;
  std::uint64_t x = 0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), x, 10);
  if (ec != std::errc() || ptr != t.data() + t.size()) return false;
  *out = x;
  return true;
}

std::string parse_number_list(const std::string& flag, const std::string& text,
                              const std::vector<std::size_t>& allowed_sizes, std::vector<double>* out) {
  std::vector<std::string> items;
  std::size_t start = 0;
  for (;;) {
    const auto comma = text.find(',', start);
    items.push_back(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  bool size_ok = false;
  for (std::size_t n : allowed_sizes) size_ok = size_ok || items.size() == n;
  if (!size_ok)
    return flag + ": expected " + join_sizes(allowed_sizes) + " comma-separated numbers, got " +
           std::to_string(items.size()) + " in '" + text + "'";
  std::vector<double> values;
  for (std::size_t j = 0; j < items.size(); ++j) {
    double x = 0;
    if (!parse_number(items[j], &x))
      return flag + ": element " + std::to_string(j + 1) + " '" + trim(items[j]) +
             "' is not a finite number (in '" + text + "')";
    values.push_back(x);
  }
  *out = std::move(values);
  return {};
}

std::string format_double(double x) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
  return ec == std::errc() ? std::string(buf, ptr) : std::string("nan");
}

std::string format_short(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

}  // namespace r2r::sim
