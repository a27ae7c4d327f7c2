// Strict parsing of flag values: a whole token must be a number, numbers must be finite, lists have an exact
// length. Every error names the flag and the offending element.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace r2r::sim {

// One finite decimal number (an optional leading '+' is allowed; "nan", "inf", "1x", "" are not).
bool parse_number(const std::string& text, double* out);
// A non-negative decimal integer that fits 64 bits.
bool parse_uint64(const std::string& text, std::uint64_t* out);

// "a,b,c" into numbers; `allowed_sizes` lists the accepted counts. Returns "" or a message naming `flag`.
std::string parse_number_list(const std::string& flag, const std::string& text,
                              const std::vector<std::size_t>& allowed_sizes, std::vector<double>* out);

// Shortest text that reads back as the same double (std::to_chars).
std::string format_double(double x);
// Four significant digits, for titles and messages meant to be read ("nan" for NaN).
std::string format_short(double x);

}  // namespace r2r::sim
