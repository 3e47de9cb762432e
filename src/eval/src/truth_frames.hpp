#pragma once

// Rows of a detector or tracker grouped by the truth time nearest them: shared by the detection
// and the track metrics.

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <iterator>
#include <map>
#include <vector>

namespace evmocap::eval::detail {

/// @return `configured`, or when negative half the median spacing of the frames' times.
template <class Frame>
[[nodiscard]] std::int64_t max_time_offset_us(const std::map<std::int64_t, Frame>& frames,
                                              std::int64_t configured) {
  if (configured >= 0) return configured;
  std::vector<std::int64_t> spacing;
  for (auto it = std::next(frames.begin()); it != frames.end(); ++it)
    spacing.push_back(it->first - std::prev(it)->first);
  if (spacing.empty()) return 0;
  const auto middle = spacing.begin() + static_cast<std::ptrdiff_t>(spacing.size() / 2);
  std::nth_element(spacing.begin(), middle, spacing.end());
  return *middle / 2;
}

/// @return the frame nearest `t_us` when within `max_offset_us`, else nullptr. `frames` is not
/// empty.
template <class Frame>
[[nodiscard]] Frame* nearest_frame(std::map<std::int64_t, Frame>& frames, std::int64_t t_us,
                                   std::int64_t max_offset_us) {
  auto after = frames.lower_bound(t_us);
  auto nearest = after;
  if (after == frames.end() ||
      (after != frames.begin() && t_us - std::prev(after)->first < after->first - t_us))
    nearest = std::prev(after);
  return std::abs(nearest->first - t_us) > max_offset_us ? nullptr : &nearest->second;
}

}  // namespace evmocap::eval::detail
