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

#if defined(__SSE2__)
#include <emmintrin.h>
#define EVMOCAP_TEXT_FAST_PATH 1
#endif

#include "detail/reader_base.hpp"
#include "detail/readers.hpp"
#include "detail/text_util.hpp"

namespace evmocap::io::detail {
namespace {

constexpr std::size_t kMaxLine = 4096;
// The fast path classifies 32 bytes of a line at once and may read 8 bytes past any digit run
// in them, so it needs this many readable bytes from the line's start.
constexpr std::size_t kFastPathReadable = 48;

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

/// Whether `bits` has exactly `n` (>= 1) bits set (popcount is a library call without -mpopcnt).
inline bool has_bit_count(std::uint32_t bits, int n) {
  for (int i = 1; i < n; ++i) bits &= bits - 1;
  return bits != 0 && (bits & (bits - 1)) == 0;
}

/// The value of the `n` (1..8) decimal digits at `q`; reads 8 bytes from `q`.
inline std::uint64_t parse_digits_upto8(const char* q, unsigned n) {
  std::uint64_t v = 0;
  std::memcpy(&v, q, 8);
  v -= 0x3030303030303030ull;  // bytes past the run become garbage, shifted out next
  v <<= 8 * (8 - n);           // the first digit is the lowest byte: pad with leading zeros
  v = (v * 10 + (v >> 8)) & 0x00FF00FF00FF00FFull;    // digit pairs
  v = (v * 100 + (v >> 16)) & 0x0000FFFF0000FFFFull;  // groups of four
  return (v * 10000 + (v >> 32)) & 0xFFFFFFFFull;     // all eight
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
#if EVMOCAP_TEXT_FAST_PATH
        if (fast_path_ready() && end - p >= static_cast<std::ptrdiff_t>(kFastPathReadable)) {
          const char* const next_line =
              parse_line_fast(p, output, bytes_.offset() + static_cast<std::uint64_t>(p - begin));
          if (next_line != nullptr) {
            p = next_line;
            continue;
          }
        }
#endif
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
  std::int64_t admit(std::int64_t t_us, std::uint64_t offset) {
    return guard_.admit(t_us, counters_, bytes_.name(), offset);
  }

  static const char* find_last_newline(const char* begin, const char* end) {
    for (const char* p = end; p > begin; --p) {
      if (p[-1] == '\n') return p - 1;
    }
    return nullptr;
  }

  /// The fast path takes only lines after the first event line, once the time unit is known.
  [[nodiscard]] bool fast_path_ready() const {
    return options_.simd && unit_ != TimeUnit::kUnknown;
  }

#if EVMOCAP_TEXT_FAST_PATH
  /// Parses the common line "digits[.digits] x y p" (p 0 or 1, separators of spaces, tabs or
  /// commas, optional CR) from one 32-byte classification, without a branch per character.
  /// @return the start of the next line, or nullptr to leave the line to parse_line (anything
  /// else, and every error, goes there).
  const char* parse_line_fast(const char* p, DecodeOutput& output, std::uint64_t offset) {
    const __m128i lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
    const __m128i hi = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16));
    const auto mask_of = [&](auto&& test) {
      return static_cast<std::uint32_t>(_mm_movemask_epi8(test(lo))) |
             static_cast<std::uint32_t>(_mm_movemask_epi8(test(hi))) << 16;
    };
    const auto equal_to = [](char c) {
      return [c](__m128i b) { return _mm_cmpeq_epi8(b, _mm_set1_epi8(c)); };
    };
    const std::uint32_t newline = mask_of(equal_to('\n'));
    if (newline == 0) return nullptr;  // longer than 31 bytes
    const unsigned length = static_cast<unsigned>(__builtin_ctz(newline));
    const std::uint32_t in_line = (1u << length) - 1;
    // Bytes above 127 compare as negative and are not digits.
    const std::uint32_t digit = in_line & mask_of([](__m128i b) {
                                  return _mm_and_si128(_mm_cmpgt_epi8(b, _mm_set1_epi8('0' - 1)),
                                                       _mm_cmplt_epi8(b, _mm_set1_epi8('9' + 1)));
                                });
    const std::uint32_t comma = in_line & mask_of(equal_to(','));
    const std::uint32_t blank =
        in_line & (mask_of(equal_to(' ')) | mask_of(equal_to('\t')) | comma);
    const std::uint32_t point = in_line & mask_of(equal_to('.'));
    const std::uint32_t cr = in_line & mask_of(equal_to('\r'));
    if ((digit | blank | point | cr) != in_line || (digit & 1u) == 0) return nullptr;
    if (cr != 0 && cr != 1u << (length - 1)) return nullptr;
    std::uint32_t starts = digit & ~(digit << 1);
    std::uint32_t ends = digit & ~(digit >> 1);
    const bool seconds = unit_ == TimeUnit::kSeconds;
    if (!has_bit_count(starts, seconds ? 5 : 4)) return nullptr;

    const auto next_run = [&](unsigned& first, unsigned& count) {
      first = static_cast<unsigned>(__builtin_ctz(starts));
      count = static_cast<unsigned>(__builtin_ctz(ends)) + 1 - first;
      starts &= starts - 1;
      ends &= ends - 1;
    };
    unsigned first = 0, count = 0;
    std::int64_t t_us = 0;
    next_run(first, count);
    if (seconds) {
      // One point, right between the integer and the fraction; at most 6 fraction digits
      // (rounding a 7th is parse_line's).
      if (count > 8 || point != 1u << count) return nullptr;
      const std::uint64_t integer = parse_digits_upto8(p, count);
      next_run(first, count);
      if (first != static_cast<unsigned>(__builtin_ctz(point)) + 1u || count > 6) return nullptr;
      static constexpr std::uint32_t kScale[7] = {1000000, 100000, 10000, 1000, 100, 10, 1};
      t_us = static_cast<std::int64_t>(integer * 1000000u +
                                       parse_digits_upto8(p + first, count) * kScale[count]);
    } else {
      if (point != 0 || count > 16) return nullptr;
      t_us = static_cast<std::int64_t>(count <= 8 ? parse_digits_upto8(p, count)
                                                  : parse_digits_upto8(p, count - 8) * 100000000u +
                                                        parse_digits_upto8(p + count - 8, 8));
    }
    next_run(first, count);
    if (count > 5) return nullptr;
    const std::uint64_t x = parse_digits_upto8(p + first, count);
    next_run(first, count);
    if (count > 5) return nullptr;
    const std::uint64_t y = parse_digits_upto8(p + first, count);
    next_run(first, count);
    if (count != 1 || p[first] > '1' || x > 65535 || y > 65535) return nullptr;
    // parse_line allows only blanks (no commas) after the polarity.
    if ((comma >> first) != 0) return nullptr;
    const std::uint8_t polarity = p[first] == '1' ? kOn : kOff;

    ++line_;
    if (!limits_.contains(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y))) {
      ++counters_.events_outside_sensor;
      note_problem(offset);
    } else {
      *output.out++ = Event{admit(t_us, offset), static_cast<std::uint16_t>(x),
                            static_cast<std::uint16_t>(y), polarity};
    }
    return p + length + 1;
  }
#endif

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
    *output.out++ = Event{admit(t_us, offset), static_cast<std::uint16_t>(x),
                          static_cast<std::uint16_t>(y), polarity};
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
