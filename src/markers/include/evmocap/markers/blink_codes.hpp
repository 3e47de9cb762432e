#pragma once

/// @file
/// @brief Blink codes as LED identities: many LEDs share one carrier frequency, each on only in
/// the carrier periods its code's bits set, so the intervals between one pixel's transitions
/// are whole carrier periods and their cyclic sequence (the gaps between set bits) names the
/// code. Identities then need no frequency band each: a few dozen LEDs fit where pure
/// frequencies give a dozen.
///
/// Per pixel and transition type the decoder keeps the last gaps (4 bits each), and a
/// transition whose last gaps are a whole cycle of exactly one code is a vote for that code.
/// Codes are checked at setup so that no window of one code's stream reads as another code.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/markers/transitions.hpp>
#include <span>
#include <string>
#include <vector>

namespace evmocap::markers {

/// @return the gaps, in carrier periods, between the set bits of a cyclic code, starting at its
/// first set bit, reduced to one period when the code repeats itself ("1010" gives {2}).
[[nodiscard]] std::vector<int> blink_code_gaps(const std::vector<bool>& bits);

/// @return a code as a string of 0 and 1.
[[nodiscard]] std::string blink_code_text(const std::vector<bool>& bits);

/// @brief Decodes blink codes sharing one carrier from transitions; allocation-free per call.
class BlinkCodeDecoder {
 public:
  static constexpr int kMaxGap = 15;       ///< carrier periods between two set bits
  static constexpr int kMaxCodeGaps = 16;  ///< set bits of one code
  static constexpr double kToleranceDefault = 0.2;

  /// @param tolerance how far (in carrier periods) an interval may be from a whole number of
  /// them and still count.
  /// @throws ConfigError when a code has no set bit, a gap above kMaxGap, more than kMaxCodeGaps
  /// set bits, or two codes could be mistaken for each other.
  BlinkCodeDecoder(SensorGeometry geometry, double carrier_hz, std::vector<std::vector<bool>> codes,
                   double tolerance = kToleranceDefault);

  [[nodiscard]] double carrier_hz() const { return carrier_hz_; }
  [[nodiscard]] std::size_t codes() const { return code_count_; }
  /// @return the longest interval in whole carrier periods that a code produces.
  [[nodiscard]] int longest_gap() const { return longest_gap_; }

  /// @return the index of the code whose whole cycle this transition completes, or -1.
  int decode(const Transition& t) {
    std::uint64_t& history =
        history_[(static_cast<std::size_t>(t.y) * width_ + t.x) * 2 + (t.rising ? 1 : 0)];
    const double periods = static_cast<double>(t.interval_us) * carrier_per_us_;
    const auto gap = static_cast<std::int64_t>(periods + 0.5);
    if (t.interval_us <= 0 || gap < 1 || gap > kMaxGap ||
        std::abs(periods - static_cast<double>(gap)) > tolerance_) {
      history = 0;  // not a whole number of periods: the sequence starts again
      return -1;
    }
    history = (history << 4) | static_cast<std::uint64_t>(gap);
    for (const Window& window : windows_) {
      const std::uint64_t key = history & window.mask;
      if ((history >> (4 * (window.gaps - 1))) == 0) return -1;  // not enough gaps yet
      const auto first = keys_.begin() + static_cast<std::ptrdiff_t>(window.begin);
      const auto last = keys_.begin() + static_cast<std::ptrdiff_t>(window.end);
      const auto found = std::lower_bound(first, last, key,
                                          [](const Key& k, std::uint64_t v) { return k.key < v; });
      if (found != last && found->key == key) return static_cast<int>(found->code);
    }
    return -1;
  }

 private:
  struct Key {
    std::uint64_t key;
    std::uint32_t code;
  };
  struct Window {  // every code whose cycle has this many gaps
    int gaps;
    std::uint64_t mask;
    std::size_t begin, end;  // into keys_
  };

  std::size_t width_;
  double carrier_hz_;
  double carrier_per_us_;
  double tolerance_;
  std::size_t code_count_;
  int longest_gap_{0};
  std::vector<Window> windows_;  // by gap count, shortest first
  std::vector<Key> keys_;        // every rotation of every code's cycle, ascending per window
  std::vector<std::uint64_t> history_;  // per pixel and transition type: the last gaps
};

}  // namespace evmocap::markers
