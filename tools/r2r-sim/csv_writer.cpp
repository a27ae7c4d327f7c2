#include "csv_writer.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace r2r::sim {

CsvWriter::CsvWriter(std::initializer_list<std::string_view> columns) : columns_(columns.size()) {
  bool first = true;
  for (std::string_view c : columns) {
    if (!first) text_ += ',';
    text_ += c;
    first = false;
  }
  text_ += '\n';
}

void CsvWriter::row(std::initializer_list<double> values) {
  if (values.size() != columns_) {
    std::fprintf(stderr, "CsvWriter: row of %zu values for %zu columns\n", values.size(), columns_);
    std::abort();
  }
  bool first = true;
  char buf[32];
  for (double x : values) {
    if (!first) text_ += ',';
    first = false;
    if (std::isnan(x)) continue;  // missing: empty field
    const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
    text_.append(buf, ptr);
  }
  text_ += '\n';
  ++rows_;
}

}  // namespace r2r::sim
