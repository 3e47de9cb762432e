#pragma once

/// @file
/// @brief Running summary of an event stream: counts, polarity split, time and pixel ranges.

#include <algorithm>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <limits>

namespace evmocap {

/// @brief Accumulates counts and ranges over any number of batches, in one pass, O(1) memory.
class EventStatistics {
 public:
  /// @brief Adds a batch of events (any order).
  void add(EventSpan events) {
    std::uint64_t on = 0;
    std::int64_t t_min = t_first_us_, t_max = t_last_us_;
    std::uint16_t x_min = x_min_, x_max = x_max_, y_min = y_min_, y_max = y_max_;
    for (const Event& e : events) {
      on += e.polarity;
      t_min = std::min(t_min, e.t_us);
      t_max = std::max(t_max, e.t_us);
      x_min = std::min(x_min, e.x);
      x_max = std::max(x_max, e.x);
      y_min = std::min(y_min, e.y);
      y_max = std::max(y_max, e.y);
    }
    count_ += events.size();
    on_ += on;
    t_first_us_ = t_min;
    t_last_us_ = t_max;
    x_min_ = x_min;
    x_max_ = x_max;
    y_min_ = y_min;
    y_max_ = y_max;
  }

  /// @return number of events added.
  [[nodiscard]] std::uint64_t count() const { return count_; }
  /// @return number of ON events.
  [[nodiscard]] std::uint64_t on() const { return on_; }
  /// @return number of OFF events.
  [[nodiscard]] std::uint64_t off() const { return count_ - on_; }
  /// @return earliest time seen, µs (meaningful only when count() > 0).
  [[nodiscard]] std::int64_t t_first_us() const { return t_first_us_; }
  /// @return latest time seen, µs (meaningful only when count() > 0).
  [[nodiscard]] std::int64_t t_last_us() const { return t_last_us_; }
  [[nodiscard]] std::uint16_t x_min() const { return x_min_; }
  [[nodiscard]] std::uint16_t x_max() const { return x_max_; }
  [[nodiscard]] std::uint16_t y_min() const { return y_min_; }
  [[nodiscard]] std::uint16_t y_max() const { return y_max_; }
  /// @return events per second over [t_first, t_last], or 0 for fewer than two distinct times.
  [[nodiscard]] double rate_hz() const {
    if (count_ < 2 || t_last_us_ <= t_first_us_) return 0.0;
    return static_cast<double>(count_) * 1e6 / static_cast<double>(t_last_us_ - t_first_us_);
  }

 private:
  std::uint64_t count_{0};
  std::uint64_t on_{0};
  std::int64_t t_first_us_{std::numeric_limits<std::int64_t>::max()};
  std::int64_t t_last_us_{std::numeric_limits<std::int64_t>::min()};
  std::uint16_t x_min_{std::numeric_limits<std::uint16_t>::max()};
  std::uint16_t x_max_{0};
  std::uint16_t y_min_{std::numeric_limits<std::uint16_t>::max()};
  std::uint16_t y_max_{0};
};

}  // namespace evmocap
