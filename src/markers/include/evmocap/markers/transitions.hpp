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

namespace detail {
/// Whether the CPU runs the detector's AVX-512 loop (F, CD and BW).
bool detector_avx512_available();
/// The detector's AVX-512 loop (transitions_avx512.cpp) over events [0, n), n a multiple of 16,
/// 16 at a time: each gathers its pixels' states and times, and scatters them back. It stops at
/// a group of 16 whose last event is at or after `end_us`, or with a pixel in it twice, which
/// the caller feeds one event at a time. Writes {x, y, kept index} records as the detector's
/// kept-interval loop does, up to 16 past the last kept one.
/// @return {events consumed, transitions kept}.
std::pair<std::size_t, std::size_t> detect_kept_avx512(const Event* events, std::size_t n,
                                                       std::int64_t end_us, std::uint32_t width,
                                                       std::uint32_t* state, std::uint32_t* times,
                                                       const std::uint32_t* keep,
                                                       std::uint32_t keep_size, void* out);
/// Whether the CPU runs the detector's AVX2 loop.
bool detector_avx2_available();
/// The same loop in AVX2 (transitions_avx2.cpp), 8 events at a time (n a multiple of 8): it
/// gathers as the AVX-512 one does, but puts the states and times back one by one.
std::pair<std::size_t, std::size_t> detect_kept_avx2(const Event* events, std::size_t n,
                                                     std::int64_t end_us, std::uint32_t width,
                                                     std::uint32_t* state, std::uint32_t* times,
                                                     const std::uint32_t* keep,
                                                     std::uint32_t keep_size, void* out);
}  // namespace detail

/// @brief Which loop detect_kept_before() runs: tests compare them.
enum class DetectorLoop {
  kScalar,   ///< one event at a time
  kAvx2,     ///< 8 at a time where the CPU has AVX2, else one at a time
  kFastest,  ///< 16 at a time where the CPU has AVX-512, else as kAvx2
};

/// @brief Per-pixel transition detector over flat arrays; allocation-free per event.
///
/// Every event reads 4 bytes of its pixel (its last polarity and which transitions it has
/// seen) and one of its two transition times, kept as the low 32 bits of the microsecond time:
/// intervals are their difference modulo 2^32, exact below 71 minutes (a blink period is far
/// shorter). Where the CPU has AVX-512 or AVX2, detect_kept_before() takes 16 or 8 events at a
/// time.
class TransitionDetector {
 public:
  explicit TransitionDetector(SensorGeometry geometry, DetectorLoop loop = DetectorLoop::kFastest)
      : width_(geometry.width),
        state_(static_cast<std::size_t>(geometry.width) * geometry.height, 0),
        times_(2 * state_.size(), 0),
        vector_(vector_loop_for(geometry, loop)) {}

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

  /// @brief detect_intervals_before() keeping only the transitions whose interval `keep`
  /// marks (non-zero), with the interval replaced by its index into `keep` (0 for an interval
  /// beyond it; keep[0] must be 0): the filter runs in the detector's loop without a branch,
  /// and saves a second pass over the transitions. With AVX-512 or AVX2, 16 or 8 events at a
  /// time.
  std::pair<std::size_t, std::size_t> detect_kept_before(EventSpan events, std::int64_t end_us,
                                                         std::span<const std::uint32_t> keep,
                                                         std::span<PixelInterval> out) {
    const std::size_t n = std::min(events.size(), out.size());
    const auto keep_size = static_cast<std::uint32_t>(keep.size());
    const auto kept = [&](const Event& e, std::uint32_t interval_us, PixelInterval& record) {
      // A mask, not a select, which GCC makes a branch, mispredicted on noise.
      const std::uint32_t index = interval_us & (0u - (interval_us < keep_size ? 1u : 0u));
      record = {e.x, e.y, index};
      return keep[index] != 0 ? 1u : 0u;
    };
    std::size_t i = 0;
    std::size_t count = 0;
    if (vector_ != Vector::kNone) {
      // Whole groups before the window's end: then the rest, one at a time.
      const std::size_t group = vector_ == Vector::kAvx512 ? 16 : 8;
      const auto loop =
          vector_ == Vector::kAvx512 ? detail::detect_kept_avx512 : detail::detect_kept_avx2;
      const std::size_t groups_end = n / group * group;
      const auto group_fits = [&] { return i < groups_end && events[i + group - 1].t_us < end_us; };
      while (group_fits()) {
        const auto [used, found] =
            loop(events.data() + i, groups_end - i, end_us, static_cast<std::uint32_t>(width_),
                 state_.data(), times_.data(), keep.data(), keep_size, out.data() + count);
        i += used;
        count += found;
        if (!group_fits()) break;
        for (const std::size_t end = i + group; i < end; ++i) {  // a pixel twice in the group
          const Step step = this->step(events[i]);
          const std::uint32_t keep_it = kept(events[i], step.interval_us, out[count]);
          count += step.transition & keep_it;
        }
      }
    }
    // The rest of the n, up to the window's end: the next call starts with whole groups again.
    const auto [rest_used, rest_found] =
        detect_into(events.subspan(i, n - i), end_us, out.subspan(count), kept);
    return {i + rest_used, count + rest_found};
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
    std::uint32_t& last = times_[2 * pixel + kind];
    const std::uint32_t previous = last;
    const std::uint32_t seen_mask = 0u - static_cast<std::uint32_t>((state & seen_bit) != 0);
    const std::uint32_t transition_mask = 0u - transition;
    last = (now & transition_mask) | (previous & ~transition_mask);
    state_[pixel] = (state & ~std::uint32_t{kLastMask}) | polarity | (seen_bit & transition_mask);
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

  // The state's bits (transitions_avx512.cpp uses the same).
  static constexpr std::uint32_t kLastOff = 1;  // bits 0-1: the last event's polarity, 0: none
  static constexpr std::uint32_t kLastOn = 2;
  static constexpr std::uint32_t kLastMask = 3;
  static constexpr std::uint32_t kSeenRise = 4;
  static constexpr std::uint32_t kSeenFall = 8;

  enum class Vector { kNone, kAvx2, kAvx512 };
  static Vector vector_loop_for(SensorGeometry geometry, DetectorLoop loop) {
    // The vector loops take pixel and time indexes as signed 32-bit, x and y as signed 16-bit.
    const std::size_t pixels = static_cast<std::size_t>(geometry.width) * geometry.height;
    if (loop == DetectorLoop::kScalar || geometry.width >= 32768 || geometry.height >= 32768 ||
        pixels >= (std::size_t{1} << 29))
      return Vector::kNone;
    if (loop == DetectorLoop::kFastest && detail::detector_avx512_available())
      return Vector::kAvx512;
    return detail::detector_avx2_available() ? Vector::kAvx2 : Vector::kNone;
  }

  std::size_t width_;
  std::vector<std::uint32_t> state_;
  std::vector<std::uint32_t> times_;  // per pixel: the low 32 bits of its last rise and fall
  Vector vector_;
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
