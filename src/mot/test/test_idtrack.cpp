#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/mot/idtrack.hpp>
#include <vector>

namespace evmocap::mot {
namespace {

ScoredBox at(std::int64_t t_us, double cx, double cy, double size = 20.0) {
  return {t_us, {cx - size / 2, cy - size / 2, cx + size / 2, cy + size / 2}, 0.9, -1};
}

TEST(IdTrack, ANewIdBeyondTheChassisWidthTheSameWithinIt) {
  IdTrack tracker({30.0, 0});
  std::vector<ScoredBox> first{at(0, 100, 100), at(0, 200, 100)};
  auto tracks = tracker.update(0, first);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0].id, 1);
  EXPECT_EQ(tracks[1].id, 2);
  // 25 px on: the same quadrotor (overwritten); 35 px from any: a new one.
  std::vector<ScoredBox> second{at(20000, 125, 100), at(20000, 200, 135)};
  tracks = tracker.update(20000, second);
  ASSERT_EQ(tracks.size(), 3u);
  EXPECT_DOUBLE_EQ(tracks[0].box.x_min_px, 115.0);
  EXPECT_EQ(tracks[0].state, TrackState::kConfirmed);
  EXPECT_EQ(tracks[1].state, TrackState::kCoasting);  // kept at its last known position
  EXPECT_DOUBLE_EQ(tracks[1].box.x_min_px, 190.0);
  EXPECT_EQ(tracks[2].id, 3);
  EXPECT_EQ(tracker.identities(), 3);
}

TEST(IdTrack, KeepsEveryIdUnlessToldToForget) {
  IdTrack keeps({30.0, 0});
  IdTrack forgets({30.0, 100000});
  const std::vector<ScoredBox> one{at(0, 50, 50)};
  (void)keeps.update(0, one);
  (void)forgets.update(0, one);
  EXPECT_EQ(keeps.update(1000000, {}).size(), 1u);
  EXPECT_TRUE(forgets.update(1000000, {}).empty());
}

TEST(IdTrack, WithoutAWidthItUsesTheNearestBoxSize) {
  IdTrack tracker;
  (void)tracker.update(0, std::vector<ScoredBox>{at(0, 100, 100, 40.0)});
  const auto tracks = tracker.update(20000, std::vector<ScoredBox>{at(20000, 135, 100)});
  ASSERT_EQ(tracks.size(), 1u);  // 35 px is within the 40 px box
  EXPECT_EQ(tracks[0].id, 1);
}

TEST(IdTrack, RefusesBadSettingsAndTimeGoingBack) {
  EXPECT_THROW(IdTrack({-1.0, 0}), ConfigError);
  EXPECT_THROW(IdTrack({10.0, -5}), ConfigError);
  IdTrack tracker;
  (void)tracker.update(1000, {});
  EXPECT_THROW((void)tracker.update(500, {}), ConfigError);
}

}  // namespace
}  // namespace evmocap::mot
