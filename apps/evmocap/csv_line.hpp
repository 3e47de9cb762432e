#pragma once

/// @file
/// @brief One line of comma-separated fields, numbers formatted as printf's "%.Nf" would but
/// without printf (std::to_chars): the CSV files of long runs.

#include <evmocap/io/text_file.hpp>
#include <string_view>

namespace evmocap::cli {

class CsvLine {
 public:
  explicit CsvLine(io::TextFileWriter& out) : out_(out) {}
  CsvLine& fixed(double value, int decimals) {
    separate();
    out_.write_fixed(value, decimals);
    return *this;
  }
  CsvLine& integer(long long value) {
    separate();
    out_.write_integer(value);
    return *this;
  }
  CsvLine& text(std::string_view value) {
    separate();
    out_.write(value);
    return *this;
  }
  void end() { out_.write("\n"); }

 private:
  void separate() {
    if (!first_) out_.write(",");
    first_ = false;
  }
  io::TextFileWriter& out_;
  bool first_{true};
};

}  // namespace evmocap::cli
