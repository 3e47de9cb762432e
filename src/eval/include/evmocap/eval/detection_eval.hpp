#pragma once

/// @file
/// @brief Detection metrics against true boxes: precision, recall and F1 at an IoU threshold,
/// and COCO-style average precision (AP50, and AP50-95 over IoU 0.50:0.05:0.95).
///
/// Each detection is scored against the true boxes of the truth time nearest it (within
/// `max_time_offset_us`); detections with no truth time that near are not scored. In each frame
/// detections are matched greedily, highest score first, each to the unmatched true box it
/// overlaps most (IoU at or above the threshold). True boxes less visible than
/// `min_visible_fraction` (mostly occluded or out of the image) are ignored, as COCO ignores
/// crowds: a detection matching one is neither right nor wrong, and missing one is no miss.

#include <evmocap/core/image_box.hpp>
#include <span>
#include <utility>
#include <vector>

namespace evmocap::eval {

struct DetectionEvalConfig {
  double iou{0.5};
  double min_visible_fraction{0.5};
  /// -1: half the median spacing of the truth's times.
  std::int64_t max_time_offset_us{-1};
};

struct DetectionEvalResult {
  std::size_t frames{0};           ///< truth times with a detection or a box to find
  std::size_t truths{0};           ///< true boxes to find (not ignored), in those frames
  std::size_t detections{0};       ///< detections scored
  std::size_t unscored{0};         ///< detections with no truth time near them
  std::size_t true_positives{0};   ///< at `iou`
  std::size_t false_positives{0};  ///< at `iou`
  std::size_t ignored{0};          ///< detections matching an ignored true box, at `iou`
  double precision{0.0};
  double recall{0.0};
  double f1{0.0};
  double ap50{0.0};
  double ap50_95{0.0};
  std::vector<std::pair<double, double>> precision_recall_50;  ///< (recall, precision) by score
};

/// @throws ConfigError for an IoU outside (0, 1] or a visible fraction outside [0, 1].
[[nodiscard]] DetectionEvalResult evaluate_detections(std::span<const ScoredBox> detections,
                                                      std::span<const TruthBox> truths,
                                                      const DetectionEvalConfig& config = {});

}  // namespace evmocap::eval
