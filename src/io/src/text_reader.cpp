// Text events, one per line: "t x y p". t in seconds (decimal) or integer microseconds, detected
// from the first event line; p as 0/1 or -1/1. Separators: spaces, tabs or commas. Lines
// starting with '#' are comments. A first line of exactly two integers is "width height" (the
// rpg_e2vid convention).

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <evmocap/core/error.hpp>
#include <string>

#include "detail/reader_base.hpp"
#include "detail/readers.hpp"
#include "detail/text_util.hpp"

namespace evmocap::io::detail {
namespace {

constexpr std::size_t kMaxLine = 4096;

enum class TimeUnit { kUnknown, kSeconds, kMicroseconds };

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}
bool is_separator(char c) {
  return c == ' ' || c == '\t' || c == ',';
}
bool is_digit(char c) {
  return c >= '0' && c <= '9';
}

/// One parsed time token.
struct TimeToken {
  bool negative{false};
  std::uint64_t integer{0};
  std::uint64_t micro{0};  // fraction, rounded to 6 digits
  bool has_point{false};
  bool has_exponent{false};
  bool carry{false};  // rounding carried into the integer part
};

class TextReader final : public ReaderBase {
 public:
  TextReader(ByteReader bytes, const ReaderOptions& options)
      : ReaderBase(std::move(bytes), options, FileFormat::kText) {
    set_geometry(std::nullopt);
    limits_ = limits_or(SensorGeometry{65535, 65535});
  }

  std::optional<EventBatchView> next() override {
    DecodeOutput output = begin_batch();
    while (output.room() > 0) {
      std::span<const std::uint8_t> window = bytes_.peek_some();
      if (window.empty()) break;
      const char* begin = reinterpret_cast<const char*>(window.data());
      const char* end = begin + window.size();
      const char* last_newline = find_last_newline(begin, end);
      if (last_newline == nullptr) {
        // No complete line buffered: widen the window, or take the unterminated last line.
        window = bytes_.peek(std::min<std::size_t>(window.size() + kMaxLine, bytes_.remaining()));
        begin = reinterpret_cast<const char*>(window.data());
        end = begin + window.size();
        last_newline = find_last_newline(begin, end);
        if (last_newline == nullptr) {
          if (window.size() < bytes_.remaining() || window.size() >= kMaxLine) {
            bytes_.fail("line " + std::to_string(line_ + 1) + " is longer than " +
                        std::to_string(kMaxLine) + " bytes");
          }
          last_newline = end;  // final line without '\n'
        }
      }
      const char* p = begin;
      const char* const lines_end = last_newline == end ? end : last_newline + 1;
      while (p < lines_end && output.room() > 0) {
        const char* eol =
            static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(lines_end - p)));
        if (eol == nullptr) eol = lines_end;
        ++line_;
        parse_line(p, eol, output, bytes_.offset() + static_cast<std::uint64_t>(p - begin));
        p = eol < lines_end ? eol + 1 : eol;
      }
      bytes_.consume(static_cast<std::size_t>(p - begin));
    }
    return end_batch(output, bytes_.at_end());
  }

 private:
  static const char* find_last_newline(const char* begin, const char* end) {
    for (const char* p = end; p > begin; --p) {
      if (p[-1] == '\n') return p - 1;
    }
    return nullptr;
  }

  [[noreturn]] void fail_line(const std::string& what, std::uint64_t offset) const {
    bytes_.fail("line " + std::to_string(line_) + ": " + what, offset);
  }

  void parse_line(const char* p, const char* end, DecodeOutput& output, std::uint64_t offset) {
    const char* const line_start = p;
    while (p < end && is_space(*p)) ++p;
    if (p == end || *p == '#') return;  // blank or comment
    if (!seen_data_line_) {
      seen_data_line_ = true;
      if (try_geometry_line(p, end, offset)) return;
    }
    const TimeToken time = parse_time(p, end, offset);
    const std::uint32_t x = parse_coordinate(p, end, "x", offset);
    const std::uint32_t y = parse_coordinate(p, end, "y", offset);
    skip_separators(p, end, offset, "polarity");
    std::uint8_t polarity = 0;
    if (*p == '0') {
      polarity = kOff;
      ++p;
    } else if (*p == '1') {
      polarity = kOn;
      ++p;
    } else if ((*p == '-' || *p == '+') && p + 1 < end && p[1] == '1') {
      polarity = *p == '+' ? kOn : kOff;
      p += 2;
    } else {
      fail_line("polarity must be 0, 1, -1 or +1",
                offset + static_cast<std::uint64_t>(p - line_start));
    }
    while (p < end && is_space(*p)) ++p;
    if (p != end) {
      fail_line("unexpected text after the polarity (want 't x y p')",
                offset + static_cast<std::uint64_t>(p - line_start));
    }
    const std::int64_t t_us = to_microseconds(time, offset);
    if (!limits_.contains(x, y)) {
      ++counters_.events_outside_sensor;
      note_problem(offset);
      return;
    }
    *output.out++ = Event{guard_.admit(t_us, counters_, bytes_.name(), offset),
                          static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y), polarity};
  }

  bool try_geometry_line(const char* p, const char* end, std::uint64_t offset) {
    std::vector<std::string_view> fields;
    std::string_view rest(p, static_cast<std::size_t>(end - p));
    for (std::string_view f : split(rest, ' ')) {
      f = trim(f);
      if (!f.empty()) fields.push_back(f);
    }
    if (fields.size() != 2) return false;
    const auto w = parse_uint(fields[0]), h = parse_uint(fields[1]);
    if (!w || !h) return false;
    set_geometry(checked_geometry(*w, *h, bytes_, offset));
    limits_ = limits_or(SensorGeometry{65535, 65535});
    return true;
  }

  void skip_separators(const char*& p, const char* end, std::uint64_t offset, const char* what) {
    const char* start = p;
    while (p < end && is_separator(*p)) ++p;
    if (p == start || p == end) fail_line(std::string("missing ") + what, offset);
  }

  std::uint32_t parse_coordinate(const char*& p, const char* end, const char* name,
                                 std::uint64_t offset) {
    skip_separators(p, end, offset, name);
    if (!is_digit(*p)) fail_line(std::string(name) + " must be a non-negative integer", offset);
    std::uint32_t value = 0;
    while (p < end && is_digit(*p)) {
      value = value * 10 + static_cast<std::uint32_t>(*p - '0');
      if (value > 65535) fail_line(std::string(name) + " exceeds 65535", offset);
      ++p;
    }
    return value;
  }

  TimeToken parse_time(const char*& p, const char* end, std::uint64_t offset) {
    TimeToken token;
    const char* const start = p;
    if (*p == '-' || *p == '+') token.negative = *p++ == '-';
    const char* digits = p;
    while (p < end && is_digit(*p)) {
      if (token.integer > 922337203685477ull) fail_line("time out of range", offset);
      token.integer = token.integer * 10 + static_cast<std::uint64_t>(*p - '0');
      ++p;
    }
    bool any_digit = p > digits;
    if (p < end && *p == '.') {
      token.has_point = true;
      ++p;
      int n = 0;
      while (p < end && is_digit(*p)) {
        const auto digit = static_cast<std::uint64_t>(*p - '0');
        if (n < 6) {
          token.micro = token.micro * 10 + digit;
        } else if (n == 6 && digit >= 5) {
          token.carry = true;  // round half up at the 7th digit
        }
        ++n;
        ++p;
      }
      for (; n < 6; ++n) token.micro *= 10;
      any_digit = any_digit || n > 0;
    }
    if (p < end && (*p == 'e' || *p == 'E')) {
      // Rare: scientific notation. Parse the whole token with strtod (seconds only).
      token.has_exponent = true;
      while (p < end && !is_separator(*p)) ++p;
      const std::string text(start, p);
      char* parsed_end = nullptr;
      const double seconds = std::strtod(text.c_str(), &parsed_end);
      if (parsed_end != text.c_str() + text.size() || !(std::abs(seconds) < 9e12)) {
        fail_line("invalid time '" + text + "'", offset);
      }
      const double us = std::round(std::abs(seconds) * 1e6);
      token.negative = seconds < 0;
      token.integer = static_cast<std::uint64_t>(us) / 1000000u;
      token.micro = static_cast<std::uint64_t>(us) % 1000000u;
      token.carry = false;
      any_digit = true;
    }
    if (!any_digit) fail_line("the time must be a number", offset);
    return token;
  }

  std::int64_t to_microseconds(const TimeToken& token, std::uint64_t offset) {
    if (unit_ == TimeUnit::kUnknown) {
      unit_ = token.has_point || token.has_exponent ? TimeUnit::kSeconds : TimeUnit::kMicroseconds;
      info_.header.emplace_back("time unit",
                                unit_ == TimeUnit::kSeconds ? "seconds" : "microseconds");
    }
    std::int64_t magnitude = 0;
    if (unit_ == TimeUnit::kMicroseconds) {
      if (token.has_point || token.has_exponent) {
        fail_line("time is not an integer, but the first line gave integer microseconds", offset);
      }
      magnitude = static_cast<std::int64_t>(token.integer);
    } else {
      if (token.integer > 9000000000000ull) fail_line("time out of range", offset);
      magnitude =
          static_cast<std::int64_t>(token.integer * 1000000u + token.micro) + (token.carry ? 1 : 0);
    }
    return token.negative ? -magnitude : magnitude;
  }

  SensorGeometry limits_{};
  TimeUnit unit_{TimeUnit::kUnknown};
  bool seen_data_line_{false};
  std::uint64_t line_{0};
};

}  // namespace

std::unique_ptr<EventReader> open_text_reader(ByteReader bytes, const ReaderOptions& options) {
  return std::make_unique<TextReader>(std::move(bytes), options);
}

}  // namespace evmocap::io::detail
