#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/eval/track_eval.hpp>
#include <vector>

namespace evmocap::eval {
namespace {

constexpr std::int64_t kFrameUs = 20000;

TruthBox truth(std::int64_t frame, const std::string& body, double x, double visible = 1.0) {
  return {frame * kFrameUs, body, {x, 10.0, x + 10.0, 20.0}, visible};
}

ScoredBox track(std::int64_t frame, std::int64_t id, double x) {
  return {frame * kFrameUs, {x, 10.0, x + 10.0, 20.0}, 1.0, id};
}

TEST(TrackEval, PerfectTracksScoreOne) {
  std::vector<TruthBox> truths;
  std::vector<ScoredBox> tracks;
  for (std::int64_t f = 0; f < 20; ++f) {
    const auto x = static_cast<double>(f);
    truths.push_back(truth(f, "a", x));
    truths.push_back(truth(f, "b", 100.0 - x));
    tracks.push_back(track(f, 7, x));
    tracks.push_back(track(f, 3, 100.0 - x));
  }
  const auto r = evaluate_tracks(tracks, truths);
  EXPECT_EQ(r.frames, 20u);
  EXPECT_EQ(r.true_positives, 40u);
  EXPECT_EQ(r.id_switches, 0u);
  EXPECT_EQ(r.fragmentations, 0u);
  EXPECT_DOUBLE_EQ(r.mota, 1.0);
  EXPECT_DOUBLE_EQ(r.motp, 1.0);
  EXPECT_DOUBLE_EQ(r.idf1, 1.0);
  EXPECT_EQ(r.mostly_tracked, 2u);
  ASSERT_EQ(r.bodies.size(), 2u);
  EXPECT_EQ(r.bodies[0].identity, 7);
  EXPECT_EQ(r.bodies[1].identity, 3);
}

TEST(TrackEval, SwappedIdentitiesAreTwoSwitchesAndHalveIdf1) {
  // Two bodies far apart; at frame 10 the tracker swaps their ids.
  std::vector<TruthBox> truths;
  std::vector<ScoredBox> tracks;
  for (std::int64_t f = 0; f < 20; ++f) {
    truths.push_back(truth(f, "a", 0.0));
    truths.push_back(truth(f, "b", 100.0));
    tracks.push_back(track(f, f < 10 ? 1 : 2, 0.0));
    tracks.push_back(track(f, f < 10 ? 2 : 1, 100.0));
  }
  const auto r = evaluate_tracks(tracks, truths);
  EXPECT_EQ(r.id_switches, 2u);
  EXPECT_DOUBLE_EQ(r.mota, 1.0 - 2.0 / 40.0);
  EXPECT_DOUBLE_EQ(r.idf1, 0.5);
  EXPECT_EQ(r.bodies[0].ids, (std::vector<std::int64_t>{1, 2}));
}

TEST(TrackEval, AGapIsAFragmentationAndMissesAndANewIdAfterItASwitch) {
  std::vector<TruthBox> truths;
  std::vector<ScoredBox> tracks;
  for (std::int64_t f = 0; f < 20; ++f) {
    truths.push_back(truth(f, "a", 0.0));
    if (f < 8) tracks.push_back(track(f, 1, 0.0));
    if (f >= 12) tracks.push_back(track(f, 5, 0.0));   // found again under a new id
    if (f == 3) tracks.push_back(track(f, 9, 200.0));  // a false track
  }
  const auto r = evaluate_tracks(tracks, truths);
  EXPECT_EQ(r.misses, 4u);
  EXPECT_EQ(r.false_positives, 1u);
  EXPECT_EQ(r.id_switches, 1u);
  EXPECT_EQ(r.fragmentations, 1u);
  EXPECT_DOUBLE_EQ(r.mota, 1.0 - (4.0 + 1.0 + 1.0) / 20.0);
  EXPECT_DOUBLE_EQ(r.precision, 16.0 / 17.0);
  EXPECT_DOUBLE_EQ(r.recall, 16.0 / 20.0);
  // IDF1: body a is id 1 (8 frames); 2 x 8 / (17 rows + 20 truths).
  EXPECT_DOUBLE_EQ(r.idf1, 16.0 / 37.0);
  EXPECT_EQ(r.bodies[0].identity, 1);
}

TEST(TrackEval, ABodyKeepsItsTrackWhileItStillMatches) {
  // A second track overlaps body a better from frame 5; a keeps track 1, which still matches.
  std::vector<TruthBox> truths;
  std::vector<ScoredBox> tracks;
  for (std::int64_t f = 0; f < 10; ++f) {
    truths.push_back(truth(f, "a", 0.0));
    tracks.push_back(track(f, 1, 2.0));
    if (f >= 5) tracks.push_back(track(f, 2, 0.0));
  }
  const auto r = evaluate_tracks(tracks, truths);
  EXPECT_EQ(r.id_switches, 0u);
  EXPECT_EQ(r.false_positives, 5u);
}

TEST(TrackEval, HiddenBodiesAreIgnored) {
  std::vector<TruthBox> truths;
  std::vector<ScoredBox> tracks;
  for (std::int64_t f = 0; f < 10; ++f) {
    const bool hidden = f >= 4 && f < 7;
    truths.push_back(truth(f, "a", 0.0, hidden ? 0.2 : 1.0));
    if (f < 4 || f == 5) tracks.push_back(track(f, 1, 0.0));  // lost under cover, kept once
    if (f >= 7) tracks.push_back(track(f, 1, 0.0));
  }
  const auto r = evaluate_tracks(tracks, truths);
  EXPECT_EQ(r.truths, 7u);
  EXPECT_EQ(r.misses, 0u);
  EXPECT_EQ(r.ignored, 1u);
  EXPECT_EQ(r.fragmentations, 0u);
  EXPECT_DOUBLE_EQ(r.mota, 1.0);
}

TEST(TrackEval, ATrackOnADroneHiddenUnderAnotherIsNoFalseTrack) {
  // b passes under a: b's true box is hidden (ignored); its track sits over both boxes.
  std::vector<TruthBox> truths{truth(0, "a", 0.0), truth(0, "b", 2.0, 0.1)};
  std::vector<ScoredBox> tracks{track(0, 1, 0.0), track(0, 2, 2.0)};
  const auto r = evaluate_tracks(tracks, truths);
  EXPECT_EQ(r.true_positives, 1u);
  EXPECT_EQ(r.false_positives, 0u);
  EXPECT_EQ(r.ignored, 1u);
  EXPECT_DOUBLE_EQ(r.idf1, 1.0);
}

TEST(TrackEval, RowsFarFromAnyTruthTimeAreUnscoredAndBadSettingsRefused) {
  std::vector<TruthBox> truths{truth(0, "a", 0.0), truth(1, "a", 0.0)};
  std::vector<ScoredBox> tracks{track(0, 1, 0.0), {500000, {0, 10, 10, 20}, 1.0, 1}};
  const auto r = evaluate_tracks(tracks, truths);
  EXPECT_EQ(r.unscored, 1u);
  EXPECT_THROW((void)evaluate_tracks(tracks, truths, {0.0, 0.5, -1}), ConfigError);
  EXPECT_THROW((void)evaluate_tracks(tracks, truths, {0.5, 1.5, -1}), ConfigError);
  EXPECT_EQ(evaluate_tracks(tracks, {}).unscored, 2u);
}

}  // namespace
}  // namespace evmocap::eval
