#pragma once

/// @file
/// @brief Half-open time slicing of time-ordered event views.

#include <algorithm>
#include <cstdint>
#include <evmocap/core/event.hpp>

namespace evmocap {

/// @brief The events of `events` with `t0_us <= t_us < t1_us`, in O(log n), without copying.
/// @param events events in non-decreasing time order.
/// @return a sub-span of `events`; empty when t1_us <= t0_us.
[[nodiscard]] inline EventSpan slice_time(EventSpan events, std::int64_t t0_us,
                                          std::int64_t t1_us) {
  if (t1_us <= t0_us) return {};
  const auto by_time = [](const Event& e, std::int64_t t) { return e.t_us < t; };
  const auto first = std::lower_bound(events.begin(), events.end(), t0_us, by_time);
  const auto last = std::lower_bound(first, events.end(), t1_us, by_time);
  return events.subspan(static_cast<std::size_t>(first - events.begin()),
                        static_cast<std::size_t>(last - first));
}

/// @return true when `events` are in non-decreasing time order.
[[nodiscard]] inline bool is_time_ordered(EventSpan events) {
  return std::is_sorted(events.begin(), events.end(),
                        [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
}

}  // namespace evmocap
