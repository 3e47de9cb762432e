#pragma once

/// @file
/// @brief The first step of the thesis pipeline: per pixel, a transition wherever an event's
/// polarity differs from the pixel's previous event (off->on: the LED switched on; on->off: it
/// switched off), and the interval between two transitions of the same type, i.e. one period
/// of a blinking LED.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <limits>
#include <vector>

namespace evmocap::markers {

/// @brief A polarity change on one pixel.
struct Transition {
  std::int64_t t_us;
  std::uint16_t x;
  std::uint16_t y;
  bool rising;               ///< off -> on
  std::int64_t interval_us;  ///< since the previous transition of the same type; 0: none yet
};

/// @brief Per-pixel transition detector over flat arrays; allocation-free per event.
class TransitionDetector {
 public:
  explicit TransitionDetector(SensorGeometry geometry)
      : width_(geometry.width),
        last_polarity_(static_cast<std::size_t>(geometry.width) * geometry.height, kNone),
        last_rise_us_(last_polarity_.size(), kNever),
        last_fall_us_(last_polarity_.size(), kNever) {}

  /// @brief Feeds events (time-ordered); calls on_transition(const Transition&) for each.
  template <class OnTransition>
  void add(EventSpan events, OnTransition&& on_transition) {
    for (const Event& e : events) {
      const std::size_t i = static_cast<std::size_t>(e.y) * width_ + e.x;
      const std::uint8_t previous = last_polarity_[i];
      last_polarity_[i] = e.polarity;
      if (previous == kNone || previous == e.polarity) continue;
      const bool rising = e.polarity == kOn;
      std::int64_t& last = rising ? last_rise_us_[i] : last_fall_us_[i];
      const std::int64_t interval = last == kNever ? 0 : e.t_us - last;
      last = e.t_us;
      on_transition(Transition{e.t_us, e.x, e.y, rising, interval});
    }
  }

 private:
  static constexpr std::uint8_t kNone = 0xFF;
  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::min();

  std::size_t width_;
  std::vector<std::uint8_t> last_polarity_;
  std::vector<std::int64_t> last_rise_us_;
  std::vector<std::int64_t> last_fall_us_;
};

/// @brief Counts of transition frequencies (1 / interval) in bins of `bin_hz` up to `max_hz`:
/// the per-pixel frequency histogram of the thesis' Figure 2.2.
class FrequencyHistogram {
 public:
  FrequencyHistogram(double bin_hz, double max_hz)
      : bin_hz_(bin_hz), counts_(static_cast<std::size_t>(max_hz / bin_hz) + 1, 0) {}

  void add(const Transition& transition) {
    if (transition.interval_us <= 0) return;
    const double frequency_hz = 1e6 / static_cast<double>(transition.interval_us);
    const auto bin = static_cast<std::size_t>(frequency_hz / bin_hz_);
    if (bin < counts_.size()) ++counts_[bin];
  }
  [[nodiscard]] double bin_hz() const { return bin_hz_; }
  [[nodiscard]] const std::vector<std::uint64_t>& counts() const { return counts_; }
  /// @return the centre frequency of bin `index`.
  [[nodiscard]] double centre_hz(std::size_t index) const {
    return (static_cast<double>(index) + 0.5) * bin_hz_;
  }

 private:
  double bin_hz_;
  std::vector<std::uint64_t> counts_;
};

}  // namespace evmocap::markers
