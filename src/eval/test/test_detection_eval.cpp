#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/eval/detection_eval.hpp>
#include <vector>

namespace evmocap::eval {
namespace {

TruthBox truth(std::int64_t t_us, double x, double y, double visible = 1.0) {
  return {t_us, "drone", {x, y, x + 10.0, y + 10.0}, visible};
}

ScoredBox detection(std::int64_t t_us, double x, double y, double score) {
  return {t_us, {x, y, x + 10.0, y + 10.0}, score, -1};
}

TEST(DetectionEval, PerfectDetectionsScoreOne) {
  std::vector<TruthBox> truths;
  std::vector<ScoredBox> detections;
  for (std::int64_t t = 0; t < 10; ++t) {
    truths.push_back(truth(t * 20000, 5, 5));
    truths.push_back(truth(t * 20000, 50, 5));
    detections.push_back(detection(t * 20000, 5, 5, 0.9));
    detections.push_back(detection(t * 20000, 50, 5, 0.8));
  }
  const auto r = evaluate_detections(detections, truths);
  EXPECT_EQ(r.frames, 10u);
  EXPECT_EQ(r.true_positives, 20u);
  EXPECT_DOUBLE_EQ(r.precision, 1.0);
  EXPECT_DOUBLE_EQ(r.recall, 1.0);
  EXPECT_DOUBLE_EQ(r.f1, 1.0);
  EXPECT_DOUBLE_EQ(r.ap50, 1.0);
  EXPECT_DOUBLE_EQ(r.ap50_95, 1.0);
}

TEST(DetectionEval, AWrongBoxAndAMissCountAsCocoCountsThem) {
  // Two frames, two boxes each; three right detections (0.9, 0.8, 0.6), one wrong (0.7) and one
  // box missed. Precision 3/4, recall 3/4. By score: right, right, wrong, right: precision at
  // recall 1/4, 2/4 is 1, at 3/4 it is 3/4; none reaches recall 1. AP = (51 x 1 + 25 x 0.75)/101.
  const std::vector<TruthBox> truths = {truth(0, 0, 0), truth(0, 40, 0), truth(20000, 0, 0),
                                        truth(20000, 40, 0)};
  const std::vector<ScoredBox> detections = {detection(0, 0, 0, 0.9), detection(0, 40, 0, 0.8),
                                             detection(20000, 80, 80, 0.7),
                                             detection(20000, 0, 0, 0.6)};
  const auto r = evaluate_detections(detections, truths);
  EXPECT_EQ(r.true_positives, 3u);
  EXPECT_EQ(r.false_positives, 1u);
  EXPECT_DOUBLE_EQ(r.precision, 0.75);
  EXPECT_DOUBLE_EQ(r.recall, 0.75);
  EXPECT_NEAR(r.ap50, (51.0 + 25.0 * 0.75) / 101.0, 1e-12);
}

TEST(DetectionEval, ABoxOffByAFewPixelsPassesTheLowThresholdsOnly) {
  // 10 x 10 boxes 1.5 px apart in x: IoU 8.5 / 11.5 = 0.739, right at IoU 0.50 to 0.70, wrong
  // from 0.75: AP50-95 = 5/10.
  const std::vector<TruthBox> truths = {truth(0, 0, 0)};
  const std::vector<ScoredBox> detections = {detection(0, 1.5, 0, 0.9)};
  const auto r = evaluate_detections(detections, truths);
  EXPECT_DOUBLE_EQ(r.ap50, 1.0);
  EXPECT_NEAR(r.ap50_95, 0.5, 1e-12);
}

TEST(DetectionEval, HiddenBoxesAreIgnoredAndFarTimesUnscored) {
  const std::vector<TruthBox> truths = {truth(0, 0, 0), truth(0, 40, 0, 0.2), truth(20000, 0, 0),
                                        truth(40000, 0, 0)};
  // The hidden box found: ignored; not found at 20 ms: no miss; a detection 1 s away: unscored.
  const std::vector<ScoredBox> detections = {
      detection(0, 0, 0, 0.9), detection(0, 40, 0, 0.8), detection(20000, 0, 0, 0.9),
      detection(40000, 0, 0, 0.9), detection(1000000, 0, 0, 0.9)};
  const auto r = evaluate_detections(detections, truths);
  EXPECT_EQ(r.ignored, 1u);
  EXPECT_EQ(r.unscored, 1u);
  EXPECT_EQ(r.truths, 3u);
  EXPECT_DOUBLE_EQ(r.precision, 1.0);
  EXPECT_DOUBLE_EQ(r.recall, 1.0);
}

TEST(DetectionEval, RefusesThresholdsOutOfRange) {
  DetectionEvalConfig bad;
  bad.iou = 0.0;
  EXPECT_THROW((void)evaluate_detections({}, {}, bad), ConfigError);
  bad = {};
  bad.min_visible_fraction = 1.5;
  EXPECT_THROW((void)evaluate_detections({}, {}, bad), ConfigError);
}

}  // namespace
}  // namespace evmocap::eval
