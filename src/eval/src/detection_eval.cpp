#include <algorithm>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/detection_eval.hpp>
#include <map>

#include "truth_frames.hpp"

namespace evmocap::eval {
namespace {

struct Frame {
  std::vector<const TruthBox*> truths;
  std::vector<const ScoredBox*> detections;
};

/// Whether each detection is right (1), wrong (0) or ignored (-1) at `threshold`, per frame.
void match(const Frame& frame, double threshold, double min_visible,
           std::vector<std::pair<double, int>>& outcomes) {
  std::vector<const ScoredBox*> detections = frame.detections;
  std::stable_sort(detections.begin(), detections.end(),
                   [](const ScoredBox* a, const ScoredBox* b) { return a->score > b->score; });
  std::vector<char> taken(frame.truths.size(), 0);
  for (const ScoredBox* d : detections) {
    double best = threshold;
    std::size_t match_index = frame.truths.size();
    bool best_ignored = false;
    // A box to find first; an ignored one only when no box to find overlaps enough.
    for (int pass = 0; pass < 2 && match_index == frame.truths.size(); ++pass)
      for (std::size_t i = 0; i < frame.truths.size(); ++i) {
        const bool ignored = frame.truths[i]->visible_fraction < min_visible;
        if (ignored != (pass == 1) || (taken[i] && !ignored)) continue;
        const double overlap = intersection_over_union(d->box, frame.truths[i]->box);
        if (overlap >= best) {
          best = overlap;
          match_index = i;
          best_ignored = ignored;
        }
      }
    if (match_index == frame.truths.size()) {
      outcomes.emplace_back(d->score, 0);
    } else if (best_ignored) {
      outcomes.emplace_back(d->score, -1);
    } else {
      taken[match_index] = 1;
      outcomes.emplace_back(d->score, 1);
    }
  }
}

/// COCO's 101-point interpolated average precision of scored outcomes over `truths` boxes.
double average_precision(std::vector<std::pair<double, int>> outcomes, std::size_t truths,
                         std::vector<std::pair<double, double>>* curve) {
  if (truths == 0) return 0.0;
  std::stable_sort(outcomes.begin(), outcomes.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<double> recall;
  std::vector<double> precision;
  double right = 0.0;
  double wrong = 0.0;
  for (const auto& [score, outcome] : outcomes) {
    if (outcome < 0) continue;
    (outcome == 1 ? right : wrong) += 1.0;
    recall.push_back(right / static_cast<double>(truths));
    precision.push_back(right / (right + wrong));
  }
  if (curve)
    for (std::size_t i = 0; i < recall.size(); ++i) curve->emplace_back(recall[i], precision[i]);
  for (std::size_t i = precision.size(); i-- > 1;)
    precision[i - 1] = std::max(precision[i - 1], precision[i]);
  double sum = 0.0;
  for (int k = 0; k <= 100; ++k) {
    const double r = k / 100.0;
    const auto it = std::lower_bound(recall.begin(), recall.end(), r - 1e-12);
    if (it != recall.end()) sum += precision[static_cast<std::size_t>(it - recall.begin())];
  }
  return sum / 101.0;
}

}  // namespace

DetectionEvalResult evaluate_detections(std::span<const ScoredBox> detections,
                                        std::span<const TruthBox> truths,
                                        const DetectionEvalConfig& config) {
  if (!(config.iou > 0.0 && config.iou <= 1.0)) throw ConfigError("iou", "must lie in (0, 1]");
  if (!(config.min_visible_fraction >= 0.0 && config.min_visible_fraction <= 1.0))
    throw ConfigError("min_visible_fraction", "must lie in [0, 1]");
  DetectionEvalResult result;
  std::map<std::int64_t, Frame> frames;
  for (const TruthBox& t : truths) frames[t.t_us].truths.push_back(&t);
  if (frames.empty()) {
    result.unscored = detections.size();
    return result;
  }
  const std::int64_t max_offset_us = detail::max_time_offset_us(frames, config.max_time_offset_us);
  for (const ScoredBox& d : detections) {
    Frame* frame = detail::nearest_frame(frames, d.t_us, max_offset_us);
    if (frame == nullptr) {
      ++result.unscored;
      continue;
    }
    frame->detections.push_back(&d);
  }
  std::vector<std::vector<std::pair<double, int>>> outcomes(10);
  for (const auto& [t_us, frame] : frames) {
    std::size_t to_find = 0;
    for (const TruthBox* t : frame.truths)
      to_find += t->visible_fraction >= config.min_visible_fraction;
    if (to_find == 0 && frame.detections.empty()) continue;
    ++result.frames;
    result.truths += to_find;
    result.detections += frame.detections.size();
    for (int k = 0; k < 10; ++k)
      match(frame, 0.5 + 0.05 * k, config.min_visible_fraction,
            outcomes[static_cast<std::size_t>(k)]);
    std::vector<std::pair<double, int>> at_threshold;
    match(frame, config.iou, config.min_visible_fraction, at_threshold);
    for (const auto& [score, outcome] : at_threshold) {
      result.true_positives += outcome == 1;
      result.false_positives += outcome == 0;
      result.ignored += outcome < 0;
    }
  }
  const auto tp = static_cast<double>(result.true_positives);
  const auto scored = static_cast<double>(result.true_positives + result.false_positives);
  result.precision = scored > 0.0 ? tp / scored : (result.truths == 0 ? 1.0 : 0.0);
  result.recall = result.truths > 0 ? tp / static_cast<double>(result.truths) : 1.0;
  result.f1 = result.precision + result.recall > 0.0
                  ? 2.0 * result.precision * result.recall / (result.precision + result.recall)
                  : 0.0;
  double sum = 0.0;
  for (std::size_t k = 0; k < 10; ++k) {
    const double ap = average_precision(outcomes[k], result.truths,
                                        k == 0 ? &result.precision_recall_50 : nullptr);
    if (k == 0) result.ap50 = ap;
    sum += ap;
  }
  result.ap50_95 = sum / 10.0;
  return result;
}

}  // namespace evmocap::eval
