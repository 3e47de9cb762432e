#pragma once

/// @file
/// @brief Half-open time slicing of time-ordered event views.

#include <algorithm>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <limits>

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

/// @brief The events a live sensor would hand over first: at most `max_events`, and none
/// `max_span_us` or more after the first. Feeding a file in such deliveries makes a latency
/// measured from each hand-over that of a stream, however sparse its events.
/// @param events events in non-decreasing time order (others still give at least one event).
/// @return a prefix of `events`, non-empty unless `events` is.
[[nodiscard]] inline EventSpan next_delivery(EventSpan events, std::size_t max_events,
                                             std::int64_t max_span_us) {
  if (events.empty()) return {};
  const EventSpan head = events.first(std::clamp<std::size_t>(max_events, 1, events.size()));
  const std::int64_t span_us = std::max<std::int64_t>(max_span_us, 1);
  const std::int64_t first_us = head.front().t_us;
  const std::int64_t end_us = first_us > std::numeric_limits<std::int64_t>::max() - span_us
                                  ? std::numeric_limits<std::int64_t>::max()
                                  : first_us + span_us;
  const auto last = std::lower_bound(head.begin() + 1, head.end(), end_us,
                                     [](const Event& e, std::int64_t t) { return e.t_us < t; });
  return head.first(static_cast<std::size_t>(last - head.begin()));
}

/// @return true when `events` are in non-decreasing time order.
[[nodiscard]] inline bool is_time_ordered(EventSpan events) {
  return std::is_sorted(events.begin(), events.end(),
                        [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
}

}  // namespace evmocap
