#pragma once

// The CSV readers' shared parts (internal to io): lines, fields, numbers.

#include <charconv>
#include <cmath>
#include <cstdint>
#include <evmocap/core/error.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace evmocap::io::csv {

/// A line's comma-separated fields, blanks around each trimmed.
inline std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    std::string_view field =
        line.substr(start, comma == std::string_view::npos ? line.npos : comma - start);
    while (!field.empty() && (field.front() == ' ' || field.front() == '\t'))
      field.remove_prefix(1);
    while (!field.empty() && (field.back() == ' ' || field.back() == '\t' || field.back() == '\r'))
      field.remove_suffix(1);
    fields.push_back(field);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return fields;
}

/// A finite number, the whole field.
inline bool number(std::string_view text, double& value) {
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  return error == std::errc() && end == text.data() + text.size() && std::isfinite(value);
}

/// Calls `on_line(fields, fail)` for each non-blank line, `fail(what)` making the FormatError
/// that names the line and its byte.
template <class OnLine>
void for_each_line(const std::string& text, const std::string& file, OnLine&& on_line) {
  std::size_t line_start = 0;
  std::size_t line_number = 0;
  while (line_start < text.size()) {
    std::size_t line_end = text.find('\n', line_start);
    if (line_end == std::string::npos) line_end = text.size();
    ++line_number;
    const std::string_view line(text.data() + line_start, line_end - line_start);
    const auto where = static_cast<std::uint64_t>(line_start);
    const auto fail = [&](const std::string& what) {
      return FormatError("line " + std::to_string(line_number) + ": " + what, file, where);
    };
    line_start = line_end + 1;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    on_line(split(line), fail);
  }
}

}  // namespace evmocap::io::csv
