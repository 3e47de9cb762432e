#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/detect/hidden_drones.hpp>
#include <vector>

namespace evmocap::detect {
namespace {

constexpr std::int64_t kWindow_us = 20000;

Detection box_at(std::int64_t t_us, double x_px, double y_px, double size_px, double score) {
  return {t_us, x_px, y_px, x_px + size_px, y_px + size_px, score, 0};
}

HiddenDrones keeper(std::int64_t keep_hidden_us = 1'000'000) {
  return HiddenDrones(HiddenDronesConfig{SensorGeometry{640, 480}, keep_hidden_us});
}

/// Windows 1 to `windows` of a 40 px drone hovering at (100, 100) px, alone.
void hover_alone(HiddenDrones& hidden, int windows) {
  std::vector<Detection> boxes;
  for (int w = 1; w <= windows; ++w) {
    boxes = {box_at(w * kWindow_us, 100.0, 100.0, 40.0, 0.8)};
    hidden.update(w * kWindow_us, boxes);
  }
}

// Drone A (40 px, 100 px/s to the right) alone for 0.4 s; then a larger box, drone B's, covers
// it: the network sees one drone where there are two.
TEST(HiddenDrones, ADroneUnderAnotherKeepsItsBoxMovingAtItsSpeed) {
  HiddenDrones hidden = keeper();
  std::vector<Detection> boxes;
  for (int w = 1; w <= 20; ++w) {
    const std::int64_t t = w * kWindow_us;
    boxes = {box_at(t, 100.0 + 100.0 * static_cast<double>(t) * 1e-6, 100.0, 40.0, 0.8),
             box_at(t, 300.0, 300.0, 60.0, 0.9)};
    hidden.update(t, boxes);
    ASSERT_EQ(boxes.size(), 2u);
  }
  for (int w = 21; w <= 30; ++w) {
    const std::int64_t t = w * kWindow_us;
    const double a_x = 100.0 + 100.0 * static_cast<double>(t) * 1e-6;
    boxes = {box_at(t, a_x - 20.0, 90.0, 80.0, 0.9)};  // B over A
    hidden.update(t, boxes);
    ASSERT_EQ(boxes.size(), 2u) << "window " << w;
    const ImageBox truth{a_x, 100.0, a_x + 40.0, 140.0};
    EXPECT_GT(intersection_over_union(image_box(boxes[1]), truth), 0.8) << "window " << w;
    EXPECT_EQ(boxes[1].t_us, t);
  }
  EXPECT_EQ(hidden.kept_boxes(), 10u);
}

TEST(HiddenDrones, NoBoxIsKeptWhereNothingCoversTheDrone) {
  HiddenDrones hidden = keeper();
  std::vector<Detection> boxes;
  hover_alone(hidden, 20);
  boxes = {box_at(21 * kWindow_us, 400.0, 100.0, 40.0, 0.8)};  // it left; another came
  hidden.update(21 * kWindow_us, boxes);
  EXPECT_EQ(boxes.size(), 1u);
  boxes.clear();
  hidden.update(22 * kWindow_us, boxes);  // an empty window
  EXPECT_TRUE(boxes.empty());
  EXPECT_EQ(hidden.kept_boxes(), 0u);
}

TEST(HiddenDrones, ADroneSeenOnlyBrieflyOrHiddenTooLongIsNotKept) {
  // Seen for 5 windows only (a detector's passing box): not a drone known well enough.
  HiddenDrones brief = keeper();
  std::vector<Detection> boxes;
  hover_alone(brief, 5);
  boxes = {box_at(6 * kWindow_us, 80.0, 90.0, 80.0, 0.9)};
  brief.update(6 * kWindow_us, boxes);
  EXPECT_EQ(boxes.size(), 1u);

  // Known well, hidden longer than keep_hidden_us (0.1 s): kept 5 windows, then let go.
  HiddenDrones limited = keeper(100'000);
  hover_alone(limited, 20);
  std::size_t kept_windows = 0;
  for (int w = 21; w <= 30; ++w) {
    boxes = {box_at(w * kWindow_us, 80.0, 90.0, 80.0, 0.9)};
    limited.update(w * kWindow_us, boxes);
    kept_windows += boxes.size() - 1;
  }
  EXPECT_EQ(kept_windows, 6u);  // hidden at 0.42 s, kept while no more than 0.1 s had passed
}

TEST(HiddenDrones, ABoxLongerThanWideBecomesTheOtherDronesSquareAsTheyMeet) {
  // A hovers; B comes from the right at 200 px/s, alone until its box touches A's.
  HiddenDrones hidden = keeper();
  std::vector<Detection> boxes;
  const auto b_x = [](int w) { return 230.0 - 4.0 * w; };
  for (int w = 1; w <= 22; ++w) {
    const std::int64_t t = w * kWindow_us;
    boxes = {box_at(t, 100.0, 100.0, 40.0, 0.8), box_at(t, b_x(w), 100.0, 40.0, 0.9)};
    hidden.update(t, boxes);
  }
  // They touch: one box for both, from A's left edge to B's right one.
  const std::int64_t t = 23 * kWindow_us;
  boxes = {{t, 100.0, 100.0, b_x(23) + 40.0, 140.0, 0.9, 0}};
  hidden.update(t, boxes);
  ASSERT_EQ(boxes.size(), 2u);
  EXPECT_DOUBLE_EQ(boxes[0].x_min_px, 100.0);  // A's square, at its end away from B
  EXPECT_DOUBLE_EQ(boxes[0].x_max_px, 140.0);
  const ImageBox b_truth{b_x(23), 100.0, b_x(23) + 40.0, 140.0};
  EXPECT_GT(intersection_over_union(image_box(boxes[1]), b_truth), 0.8);
}

TEST(HiddenDrones, BadSettingsAreConfigErrors) {
  EXPECT_THROW(HiddenDrones(HiddenDronesConfig{SensorGeometry{640, 480}, -1}), ConfigError);
  EXPECT_THROW(HiddenDrones(HiddenDronesConfig{SensorGeometry{0, 0}, 1'000'000}), ConfigError);
  HiddenDrones off = keeper(0);
  std::vector<Detection> boxes;
  hover_alone(off, 20);
  boxes = {box_at(21 * kWindow_us, 80.0, 90.0, 80.0, 0.9)};
  off.update(21 * kWindow_us, boxes);
  EXPECT_EQ(boxes.size(), 1u);
}

}  // namespace
}  // namespace evmocap::detect
