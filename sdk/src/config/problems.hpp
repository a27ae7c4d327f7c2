// Private helpers of the config code: number formatting and the "key: message" problem lists that the
// validate() methods of the option structs return.
#pragma once

#include <string>
#include <string_view>

namespace r2r::config_detail {

// Shortest text that reads back as the same double, in the style of the case study: 6.5e-3, 0.0181, 100000.
std::string format_number(double x);

// Collects problems, one per line, as "key: message" (the format every validate() returns).
class Problems {
 public:
  void add(std::string_view key, std::string_view message);
  // Appends another validate() result with its keys prefixed, e.g. "contact." + "restitution: ...".
  void add_prefixed(std::string_view prefix, const std::string& lines);

  // Each check adds a problem and returns false when it fails; `unit` is "" for dimensionless values.
  bool finite(std::string_view key, double value);
  bool positive(std::string_view key, double value, std::string_view unit);       // finite and > 0
  bool non_negative(std::string_view key, double value, std::string_view unit);   // finite and >= 0
  bool in_range(std::string_view key, long long value, long long lo, long long hi);  // lo <= value <= hi
  // finite and lo <= value <= hi: "must be in [lo, hi]<unit>, got v"
  bool in_interval(std::string_view key, double value, double lo, double hi, std::string_view unit);

  bool empty() const { return text_.empty(); }
  const std::string& str() const { return text_; }

 private:
  std::string text_;
};

// " kg" for a unit, "" for a dimensionless value: messages read "must be > 0 kg, got -1".
std::string with_unit(std::string_view unit);

}  // namespace r2r::config_detail
