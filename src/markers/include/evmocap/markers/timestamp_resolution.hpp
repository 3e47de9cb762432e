#pragma once

/// @file
/// @brief The tick of an event stream's clock, estimated from its first timestamps. Sensors
/// tick in 1 us; a generator that renders frames and stamps events with the frame's time may
/// tick in tens or hundreds, which the frequency weighting must allow for.

#include <array>
#include <cstdint>
#include <evmocap/core/event.hpp>

namespace evmocap::markers {

class TimestampResolution {
 public:
  /// Distinct timestamps looked at before deciding.
  static constexpr int kSample = 200;
  /// Ticks tried, us: the largest that nearly every timestamp is a multiple of is taken.
  static constexpr std::array<std::int64_t, 15> kTicksUs{2,  4,   5,   8,   10,  20,  25,  40,
                                                         50, 100, 125, 200, 250, 500, 1000};
  /// Share of the timestamps that must be multiples of a tick (past the first).
  static constexpr double kShare = 0.99;

  /// Looks at time-ordered events until kSample distinct timestamps have been seen.
  void add(EventSpan events) {
    for (const Event& e : events) {
      if (done()) return;
      if (!started_) {
        first_us_ = last_us_ = e.t_us;
        started_ = true;
        continue;
      }
      if (e.t_us == last_us_) continue;
      last_us_ = e.t_us;
      ++distinct_;
      const std::int64_t since_us = e.t_us - first_us_;
      for (std::size_t k = 0; k < kTicksUs.size(); ++k)
        multiples_[k] += since_us % kTicksUs[k] == 0 ? 1 : 0;
    }
  }

  [[nodiscard]] bool done() const { return distinct_ >= kSample; }

  /// The tick, us: 1 until done(), and when no larger tick fits.
  [[nodiscard]] double resolution_us() const {
    if (!done()) return 1.0;
    for (std::size_t k = kTicksUs.size(); k-- > 0;)
      if (multiples_[k] >= kShare * distinct_) return static_cast<double>(kTicksUs[k]);
    return 1.0;
  }

 private:
  bool started_{false};
  std::int64_t first_us_{0};
  std::int64_t last_us_{0};
  int distinct_{0};
  std::array<int, kTicksUs.size()> multiples_{};
};

}  // namespace evmocap::markers
