#pragma once

/// @file
/// @brief Time types: signed 64-bit microseconds of sensor time.

#include <chrono>
#include <compare>
#include <cstdint>

namespace evmocap {

/// @brief A signed span of time in microseconds.
using Duration = std::chrono::duration<std::int64_t, std::micro>;

/// @brief A point in sensor time, in microseconds since the sensor's epoch (not Unix time unless
/// the source says so).
class Timestamp {
 public:
  constexpr Timestamp() = default;
  /// @param t_us microseconds of sensor time.
  constexpr explicit Timestamp(std::int64_t t_us) : t_us_(t_us) {}

  /// @return microseconds of sensor time.
  [[nodiscard]] constexpr std::int64_t us() const { return t_us_; }
  /// @return seconds of sensor time, as double.
  [[nodiscard]] constexpr double seconds() const { return static_cast<double>(t_us_) * 1e-6; }

  constexpr Timestamp& operator+=(Duration d) {
    t_us_ += d.count();
    return *this;
  }
  constexpr Timestamp& operator-=(Duration d) {
    t_us_ -= d.count();
    return *this;
  }
  friend constexpr Timestamp operator+(Timestamp t, Duration d) { return t += d; }
  friend constexpr Timestamp operator-(Timestamp t, Duration d) { return t -= d; }
  friend constexpr Duration operator-(Timestamp a, Timestamp b) {
    return Duration{a.t_us_ - b.t_us_};
  }
  friend constexpr auto operator<=>(Timestamp, Timestamp) = default;

 private:
  std::int64_t t_us_{0};
};

/// @brief The largest magnitude of a sensor time any reader hands out (about 36,000 years): it
/// keeps the difference of any two times, and any sum of a time and a span of them, in int64.
inline constexpr std::int64_t kMaxAbsTimeUs = std::int64_t{1} << 60;

/// @return true when `t_us` lies within ±kMaxAbsTimeUs.
[[nodiscard]] constexpr bool is_representable_time(std::int64_t t_us) {
  return static_cast<std::uint64_t>(t_us) + static_cast<std::uint64_t>(kMaxAbsTimeUs) <=
         2 * static_cast<std::uint64_t>(kMaxAbsTimeUs);
}

/// @return a Duration from seconds, rounded to the nearest microsecond.
[[nodiscard]] constexpr Duration from_seconds(double seconds) {
  const double us = seconds * 1e6;
  return Duration{static_cast<std::int64_t>(us < 0 ? us - 0.5 : us + 0.5)};
}

/// @return a Duration in seconds, as double.
[[nodiscard]] constexpr double to_seconds(Duration d) {
  return static_cast<double>(d.count()) * 1e-6;
}

}  // namespace evmocap
