// A small CSV writer into memory (the staged output writes it in one go): a header, rows of doubles at full
// precision (shortest round-trip text, std::to_chars), NaN as an empty field.
#pragma once

#include <initializer_list>
#include <string>
#include <string_view>

namespace r2r::sim {

class CsvWriter {
 public:
  explicit CsvWriter(std::initializer_list<std::string_view> columns);
  void reserve_rows(std::size_t rows) { text_.reserve(text_.size() + rows * columns_ * 24); }
  // One row; must have as many values as there are columns (checked: a programming error aborts).
  void row(std::initializer_list<double> values);
  const std::string& text() const { return text_; }
  std::size_t rows() const { return rows_; }

 private:
  std::size_t columns_ = 0;
  std::size_t rows_ = 0;
  std::string text_;
};

}  // namespace r2r::sim
