#pragma once

/// @file
/// @brief Boxes in an image: a detector's, a tracker's and the simulator's ground truth.

#include <algorithm>
#include <cstdint>
#include <string>

namespace evmocap {

/// @brief An axis-aligned box in pixels (x right, y down), the max edges exclusive.
struct ImageBox {
  double x_min_px{0.0};
  double y_min_px{0.0};
  double x_max_px{0.0};
  double y_max_px{0.0};

  [[nodiscard]] double area_px2() const {
    return std::max(0.0, x_max_px - x_min_px) * std::max(0.0, y_max_px - y_min_px);
  }
};

/// @return the area two boxes share, 0 for boxes apart.
[[nodiscard]] inline double intersection_area_px2(const ImageBox& a, const ImageBox& b) {
  const double w = std::min(a.x_max_px, b.x_max_px) - std::max(a.x_min_px, b.x_min_px);
  const double h = std::min(a.y_max_px, b.y_max_px) - std::max(a.y_min_px, b.y_min_px);
  return w > 0.0 && h > 0.0 ? w * h : 0.0;
}

/// @return intersection over union, 0 for boxes apart (or empty).
[[nodiscard]] inline double intersection_over_union(const ImageBox& a, const ImageBox& b) {
  const double intersection = intersection_area_px2(a, b);
  if (intersection <= 0.0) return 0.0;
  return intersection / (a.area_px2() + b.area_px2() - intersection);
}

/// @brief A box a detector or tracker gives at a time, with its confidence.
struct ScoredBox {
  std::int64_t t_us{0};
  ImageBox box;
  double score{1.0};
  std::int64_t id{-1};  ///< a track's identity; -1 for a detection
};

/// @brief A body's true box at a time, and how much of it is seen (in the image, not occluded).
struct TruthBox {
  std::int64_t t_us{0};
  std::string body;
  ImageBox box;
  double visible_fraction{1.0};
};

}  // namespace evmocap
