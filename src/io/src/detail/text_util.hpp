#pragma once

// Internal: small string helpers for header parsing.

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/io/byte_reader.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace evmocap::io::detail {

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

inline std::string to_lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

inline std::vector<std::string_view> split(std::string_view s, char separator) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t end = s.find(separator, start);
    parts.push_back(
        s.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return parts;
}

inline std::optional<std::uint32_t> parse_uint(std::string_view s) {
  s = trim(s);
  std::uint32_t value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc{} || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return value;
}

inline std::optional<std::int64_t> parse_int(std::string_view s) {
  s = trim(s);
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc{} || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return value;
}

/// A geometry from a header, checked to fit 16-bit coordinates and be non-empty.
inline SensorGeometry checked_geometry(std::uint64_t width, std::uint64_t height,
                                       const ByteReader& bytes, std::uint64_t offset) {
  if (width == 0 || height == 0 || width > 65535 || height > 65535) {
    bytes.fail("invalid sensor size " + std::to_string(width) + "x" + std::to_string(height),
               offset);
  }
  return SensorGeometry{static_cast<std::uint16_t>(width), static_cast<std::uint16_t>(height)};
}

/// True when every byte is printable text (or tab, CR, or UTF-8 beyond ASCII).
inline bool is_text(std::span<const std::uint8_t> bytes) {
  return std::all_of(bytes.begin(), bytes.end(),
                     [](std::uint8_t c) { return c >= 0x20 || c == '\t' || c == '\r'; });
}

}  // namespace evmocap::io::detail
