#pragma once

/// @file
/// @brief The first step of the thesis pipeline: per pixel, a transition wherever an event's
/// polarity differs from the pixel's previous event (off->on: the LED switched on; on->off: it
/// switched off), and the interval between two transitions of the same type, i.e. one period
/// of a blinking LED.

#include <algorithm>
#include <array>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <limits>
#include <span>
#include <utility>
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
///
/// Every event reads one byte of its pixel (its last polarity and which transitions it has
/// seen): a VGA sensor's bytes fit in a core's L2 cache. Only a transition also touches the
/// pixel's transition times, kept as the low 32 bits of the microsecond time: intervals are
/// their difference modulo 2^32, exact below 71 minutes (a blink period is far shorter).
class TransitionDetector {
 public:
  explicit TransitionDetector(SensorGeometry geometry)
      : width_(geometry.width),
        state_(static_cast<std::size_t>(geometry.width) * geometry.height, 0),
        times_(state_.size()) {}

  /// @brief Feeds events (time-ordered); calls on_transition(const Transition&) for each.
  template <class OnTransition>
  void add(EventSpan events, OnTransition&& on_transition) {
    std::array<Transition, 256> found;
    while (!events.empty()) {
      const auto [consumed, count] = detect(events, found);
      for (std::size_t k = 0; k < count; ++k) on_transition(found[k]);
      events = events.subspan(consumed);
    }
  }

  /// @brief Feeds up to `out.size()` events (time-ordered), writing a transition for each
  /// polarity change: a loop with no call and no data-dependent branch in it, for the hot path
  /// (whether an event is a transition, and of which kind, is as good as random: a branch on it
  /// costs a misprediction on every other event). Every event writes a transition at `out`'s
  /// end; only a transition moves the end on.
  /// @return {events consumed, transitions written}.
  std::pair<std::size_t, std::size_t> detect(EventSpan events, std::span<Transition> out) {
    return detect_before(events, std::numeric_limits<std::int64_t>::max(), out);
  }

  /// @brief The same, stopping also at the first event at or after `end_us`. Events are read
  /// in order only: a binary search for the end would touch lines far ahead first, a chain of
  /// misses to memory before the stream's prefetch has fetched them.
  std::pair<std::size_t, std::size_t> detect_before(EventSpan events, std::int64_t end_us,
                                                    std::span<Transition> out) {
    return detect_into(events, end_us, out,
                       [](const Event& e, std::uint32_t interval_us, Transition& record) {
                         record = {e.t_us, e.x, e.y, e.polarity == kOn, std::int64_t{interval_us}};
                         return 1u;
                       });
  }

  /// @brief A transition's pixel and interval only, all that a frequency weighting needs.
  struct PixelInterval {
    std::uint16_t x;
    std::uint16_t y;
    std::uint32_t interval_us;  ///< 0: the first of its kind
  };

  /// @brief detect_before() writing only each transition's pixel and interval: one 8-byte
  /// store per event.
  std::pair<std::size_t, std::size_t> detect_intervals_before(EventSpan events, std::int64_t end_us,
                                                              std::span<PixelInterval> out) {
    return detect_into(events, end_us, out,
                       [](const Event& e, std::uint32_t interval_us, PixelInterval& record) {
                         record = {e.x, e.y, interval_us};
                         return 1u;
                       });
  }

  /// @brief What a filter makes of an interval: the value to record for it (a table index,
  /// say), and 1 to keep the transition or 0 to drop it.
  struct Kept {
    std::uint32_t value;
    std::uint32_t keep;
  };

  /// @brief detect_intervals_before() keeping only the transitions that `filter(interval_us)`
  /// (returning Kept) keeps, with the value it gives in place of the interval: the filter runs
  /// in the detector's loop without a branch, and saves a second pass over the transitions.
  template <class Filter>
  std::pair<std::size_t, std::size_t> detect_kept_before(EventSpan events, std::int64_t end_us,
                                                         std::span<PixelInterval> out,
                                                         Filter filter) {
    return detect_into(events, end_us, out,
                       [&](const Event& e, std::uint32_t interval_us, PixelInterval& record) {
                         const Kept kept = filter(interval_us);
                         record = {e.x, e.y, kept.value};
                         return kept.keep;
                       });
  }

  /// @brief What one event is: a transition or not, and if it is, the interval since the last
  /// transition of its kind (0: the first of its kind).
  struct Step {
    std::uint32_t transition;
    std::uint32_t interval_us;
  };

  /// @brief Feeds one event (the next in time order): its pixel's state, without a branch.
  [[gnu::always_inline]] Step step(const Event& e) {
    const std::size_t pixel = static_cast<std::size_t>(e.y) * width_ + e.x;
    const std::uint32_t state = state_[pixel];
    const std::uint32_t rising = e.polarity == kOn ? 1u : 0u;
    const std::uint32_t polarity = kLastOff + rising;  // kLastOff or kLastOn
    const std::uint32_t last_polarity = state & kLastMask;
    // A change of polarity after a first event.
    const std::uint32_t transition =
        static_cast<std::uint32_t>(last_polarity != polarity) & (last_polarity != 0 ? 1u : 0u);
    const std::uint32_t kind = 1u - rising;  // index into last_us: 0 rise, 1 fall
    const std::uint32_t seen_bit = std::uint32_t{kSeenRise} << kind;
    const auto now = static_cast<std::uint32_t>(e.t_us);
    std::uint32_t& last = times_[pixel].last_us[kind];
    const std::uint32_t previous = last;
    const std::uint32_t seen_mask = 0u - static_cast<std::uint32_t>((state & seen_bit) != 0);
    const std::uint32_t transition_mask = 0u - transition;
    last = (now & transition_mask) | (previous & ~transition_mask);
    state_[pixel] = static_cast<std::uint8_t>((state & ~std::uint32_t{kLastMask}) | polarity |
                                              (seen_bit & transition_mask));
    return {transition, (now - previous) & seen_mask};
  }

 private:
  /// make(event, interval_us, Record&) writes the record and returns 1 to keep it, 0 not to.
  template <class Record, class MakeRecord>
  std::pair<std::size_t, std::size_t> detect_into(EventSpan events, std::int64_t end_us,
                                                  std::span<Record> out, MakeRecord make) {
    // No more events than `out` holds, so it cannot fill; and when the last of them comes before
    // `end_us`, all do: the loop then checks neither per event. (One load ahead, not a chain.)
    const std::size_t n = std::min(events.size(), out.size());
    std::size_t count = 0;
    if (n > 0 && events[n - 1].t_us < end_us) {
      for (std::size_t i = 0; i < n; ++i) {
        const Step step = this->step(events[i]);
        const std::uint32_t keep = make(events[i], step.interval_us, out[count]);
        count += step.transition & keep;
      }
      return {n, count};
    }
    std::size_t i = 0;
    for (; i < n && events[i].t_us < end_us; ++i) {
      const Step step = this->step(events[i]);
      const std::uint32_t keep = make(events[i], step.interval_us, out[count]);
      count += step.transition & keep;
    }
    return {i, count};
  }

  static constexpr std::uint8_t kLastOff = 1;  // bits 0-1: the last event's polarity, 0: none
  static constexpr std::uint8_t kLastOn = 2;
  static constexpr std::uint8_t kLastMask = 3;
  static constexpr std::uint8_t kSeenRise = 4;
  static constexpr std::uint8_t kSeenFall = 8;
  struct TransitionTimes {
    std::uint32_t last_us[2]{0, 0};  // low 32 bits of the last rise's and fall's times
  };

  std::size_t width_;
  std::vector<std::uint8_t> state_;
  std::vector<TransitionTimes> times_;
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
