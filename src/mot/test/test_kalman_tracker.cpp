#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/track_eval.hpp>
#include <evmocap/mot/idtrack.hpp>
#include <evmocap/mot/kalman_tracker.hpp>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "box_world.hpp"

namespace evmocap::mot {
namespace {

using boxworld::back_and_forth;
using boxworld::BoxDrone;
using boxworld::BoxWorldConfig;
using boxworld::circle;
using boxworld::Ghost;
using boxworld::still;
using boxworld::Vec2;

struct Outcome {
  eval::TrackEvalResult score;
  std::int64_t identities{0};
};

Outcome run(MultiTracker& tracker, const BoxWorldConfig& world) {
  std::vector<ScoredBox> rows;
  std::vector<TruthBox> truths;
  for (const auto& window : boxworld::generate_box_world(world)) {
    for (const Track& t : tracker.update(window.t_us, window.detections))
      rows.push_back({window.t_us, t.box, t.score, t.id});
    truths.insert(truths.end(), window.truths.begin(), window.truths.end());
  }
  return {eval::evaluate_tracks(rows, truths), tracker.identities()};
}

/// Six drones in three crossing pairs, at different heights (the lower one hidden while they
/// cross), with noisy, sometimes missing boxes and some clutter.
BoxWorldConfig six_crossing(std::uint64_t seed) {
  BoxWorldConfig world;
  world.seed = seed;
  world.duration_s = 12.0;
  world.clutter_per_window = 0.05;
  const auto drone = [](std::string name, std::function<Vec2(double)> path, int height) {
    BoxDrone d;
    d.name = std::move(name);
    d.centre = std::move(path);
    d.height = height;
    return d;
  };
  world.drones = {
      drone("a", back_and_forth({80, 120}, {560, 120}, 5.0), 0),
      drone("b", back_and_forth({560, 120}, {80, 120}, 5.0, 0.1), 1),
      drone("c", back_and_forth({120, 60}, {520, 420}, 6.0), 2),
      drone("d", back_and_forth({520, 60}, {120, 420}, 6.0), 3),
      drone("e", circle({320, 330}, 110, 4.0), 4),
      drone("f", circle({320, 330}, 110, -4.0, 0.5), 5),
  };
  return world;
}

TEST(KalmanTracker, SixCrossingDronesKeepTheirIdentities) {
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    KalmanTracker tracker;
    const Outcome r = run(tracker, six_crossing(seed));
    EXPECT_EQ(r.score.id_switches, 0u) << "seed " << seed;
    EXPECT_GE(r.score.idf1, 0.99) << "seed " << seed;
    EXPECT_GE(r.score.mota, 0.97) << "seed " << seed;
    EXPECT_EQ(r.identities, 6) << "seed " << seed;
  }
}

TEST(KalmanTracker, DronesThatPartUnderOneBoxAreToldApartByTheirSize) {
  // arena-6's tello3 and tello4: one flies in, stops under the other (which flies higher, so it
  // looks larger) and leaves downwards; for 0.4 s they are one box, and the two tracks inside it
  // end at one place with one speed. Only the sizes tell which is which when they part.
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    BoxWorldConfig world;
    world.seed = seed;
    world.duration_s = 2.0;
    BoxDrone low;
    low.name = "low";
    low.size_px = 44.0;
    low.centre = [](double t) {
      if (t < 0.44) return Vec2{150.0 + 250.0 * t, 62.0};
      if (t < 0.74) return Vec2{260.0, 62.0};
      return Vec2{260.0, 62.0 + 150.0 * (t - 0.74)};
    };
    BoxDrone high;
    high.name = "high";
    high.size_px = 52.0;
    high.height = 1;
    high.centre = [](double t) { return Vec2{300.0 - 50.0 * t, 100.0 - 60.0 * t}; };
    world.drones = {low, high};
    // Each drone's identity before they meet (0.3 s) and after they part (1.5 s to the end).
    std::map<std::string, std::int64_t> before;
    std::map<std::string, std::set<std::int64_t>> after;
    KalmanTracker tracker;
    for (const auto& window : boxworld::generate_box_world(world)) {
      const double t_s = static_cast<double>(window.t_us) * 1e-6;
      for (const Track& t : tracker.update(window.t_us, window.detections))
        for (const BoxDrone* d : {&low, &high}) {
          const Vec2 c = d->centre(t_s);
          const double dx = 0.5 * (t.box.x_min_px + t.box.x_max_px) - c.x;
          const double dy = 0.5 * (t.box.y_min_px + t.box.y_max_px) - c.y;
          if (std::hypot(dx, dy) > 10.0) continue;
          if (std::abs(t_s - 0.3) < 1e-6) before[d->name] = t.id;
          if (t_s >= 1.5) after[d->name].insert(t.id);
        }
    }
    ASSERT_EQ(before.size(), 2U) << "seed " << seed;
    EXPECT_NE(before["low"], before["high"]) << "seed " << seed;
    for (const char* name : {"low", "high"})
      EXPECT_EQ(after[name], std::set<std::int64_t>{before[name]}) << name << ", seed " << seed;
    EXPECT_EQ(tracker.identities(), 2) << "seed " << seed;
  }
}

TEST(KalmanTracker, IdTrackOnTheSameCrossingsIsWorse) {
  KalmanTracker kalman;
  IdTrack idtrack;
  const Outcome good = run(kalman, six_crossing(1));
  const Outcome reference = run(idtrack, six_crossing(1));
  EXPECT_GT(reference.score.id_switches, good.score.id_switches);
  EXPECT_LT(reference.score.idf1, good.score.idf1);
}

TEST(KalmanTracker, AShadowAndAReflectionGetNoIdentity) {
  BoxWorldConfig world;
  world.duration_s = 8.0;
  BoxDrone drone;
  drone.name = "tello";
  drone.centre = circle({320, 240}, 150, 5.0);
  world.drones = {drone};
  Ghost shadow;
  shadow.offset_px = {35.0, 25.0};
  Ghost reflection;
  reflection.reflection = 0.7;
  world.ghosts = {shadow, reflection};
  KalmanTracker tracker;
  const Outcome r = run(tracker, world);
  EXPECT_EQ(r.identities, 1);
  EXPECT_GE(r.score.precision, 0.99);
  EXPECT_GT(tracker.ghost_windows(), 100u);
  IdTrack idtrack;  // the paper's failure: its reflections got ids of their own
  EXPECT_GE(run(idtrack, world).identities, 3);
}

TEST(KalmanTracker, AHoveringDroneSeldomDetectedKeepsOneIdentity) {
  BoxWorldConfig world;
  world.duration_s = 10.0;
  BoxDrone hover;
  hover.name = "hover";
  hover.centre = still({200, 200});
  hover.miss_rate = 0.7;  // few body events: most windows give no box
  BoxDrone mover;
  mover.name = "mover";
  mover.centre = back_and_forth({100, 400}, {540, 400}, 4.0);
  world.drones = {hover, mover};
  KalmanTracker tracker;
  const Outcome r = run(tracker, world);
  EXPECT_EQ(r.identities, 2);
  EXPECT_EQ(r.score.id_switches, 0u);
  EXPECT_GE(r.score.recall, 0.97);  // coasting reports it between its detections
}

TEST(KalmanTracker, ADroneLostForAWhileIsFoundAgainUnderItsIdentity) {
  BoxWorldConfig world;
  world.duration_s = 6.0;
  BoxDrone d;
  d.name = "slow";
  d.centre = back_and_forth({200, 200}, {260, 220}, 6.0);
  world.drones = {d};
  KalmanTracker tracker;
  std::vector<std::int64_t> ids;
  for (auto& window : boxworld::generate_box_world(world)) {
    if (window.t_us > 2000000 && window.t_us < 3500000) window.detections.clear();  // 1.5 s
    for (const Track& t : tracker.update(window.t_us, window.detections))
      if (std::find(ids.begin(), ids.end(), t.id) == ids.end()) ids.push_back(t.id);
  }
  EXPECT_EQ(ids, (std::vector<std::int64_t>{1}));
}

TEST(KalmanTracker, HoldsThroughCameraShake) {
  BoxWorldConfig world = six_crossing(4);
  world.shake_px = 2.0;
  KalmanTracker tracker;
  const Outcome r = run(tracker, world);
  EXPECT_EQ(r.score.id_switches, 0u);
  EXPECT_GE(r.score.idf1, 0.98);
}

struct StackRun {
  std::set<std::int64_t> low_ids;   // after they part
  std::set<std::int64_t> high_ids;  // after they part
  std::int64_t identities{0};
  std::uint64_t joined{0};
  std::uint64_t found_set_aside{0};
  int stacked_windows{0};  // while one is under the other (0.7-1.5 s)
  int both_reported{0};    // of those, with both tracks reported
};

/// One drone hovers while another, smaller (lower), flies in under it, stays there for 0.9 s
/// (one box for both) and leaves downwards: five seeds under `config`.
std::vector<StackRun> identities_after_a_long_stack(const KalmanTrackerConfig& config) {
  std::vector<StackRun> runs;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    BoxWorldConfig world;
    world.seed = seed;
    world.duration_s = 3.0;
    BoxDrone low;
    low.size_px = 44.0;
    low.centre = [](double t) {
      if (t < 0.64) return Vec2{100.0 + 250.0 * t, 62.0};
      if (t < 1.54) return Vec2{260.0, 62.0};
      return Vec2{260.0, 62.0 + 150.0 * (t - 1.54)};
    };
    BoxDrone high;
    high.size_px = 52.0;
    high.height = 1;
    high.centre = [](double) { return Vec2{264.0, 66.0}; };
    world.drones = {low, high};
    std::set<std::int64_t> low_ids;
    std::set<std::int64_t> high_ids;
    KalmanTracker tracker(config);
    int stacked_windows = 0;
    int both_reported = 0;
    for (const auto& window : boxworld::generate_box_world(world)) {
      const double t_s = static_cast<double>(window.t_us) * 1e-6;
      const std::span<const Track> reported = tracker.update(window.t_us, window.detections);
      if (t_s > 0.7 && t_s < 1.5) {
        ++stacked_windows;
        both_reported += reported.size() == 2;
      }
      for (const Track& t : reported) {
        if (t_s < 2.3) continue;
        const double cx = 0.5 * (t.box.x_min_px + t.box.x_max_px);
        const double cy = 0.5 * (t.box.y_min_px + t.box.y_max_px);
        if (std::hypot(cx - low.centre(t_s).x, cy - low.centre(t_s).y) < 10.0) low_ids.insert(t.id);
        if (std::hypot(cx - 264.0, cy - 66.0) < 10.0) high_ids.insert(t.id);
      }
    }
    runs.push_back({low_ids, high_ids, tracker.identities(), tracker.joined_tracks(),
                    tracker.found_set_aside(), stacked_windows, both_reported});
  }
  return runs;
}

TEST(KalmanTracker, DronesOneOverTheOtherForLongKeepTheirIdentities) {
  // Two tracks that share a box for 0.6 s are taken for one drone seen in pieces, unless each
  // has been about the box's size while sharing it: then drones, one over the other.
  for (const StackRun& run : identities_after_a_long_stack({})) {
    EXPECT_EQ(run.low_ids.size(), 1u);
    EXPECT_EQ(run.high_ids.size(), 1u);
    EXPECT_NE(run.low_ids, run.high_ids);
    EXPECT_EQ(run.identities, 2);
    EXPECT_EQ(run.joined, 0u);
    // Both are reported all the while: the one without a box of its own is seen in the shared
    // one, not coasting (it had stopped being reported 0.5 s in, as a lost track would).
    EXPECT_GE(run.both_reported, run.stacked_windows - 1);
  }
  // Joined after 0.6 s like pieces, the low drone's track is set aside, and found again when
  // the drone comes out: its identity holds all the same.
  KalmanTrackerConfig like_pieces;
  like_pieces.stacked_one_drone_after_us = like_pieces.one_drone_after_us;
  std::size_t found_again = 0;
  for (const StackRun& run : identities_after_a_long_stack(like_pieces)) {
    EXPECT_EQ(run.identities, 2);
    found_again += run.joined > 0 && run.found_set_aside > 0;
  }
  EXPECT_GE(found_again, 3u);
}

TEST(KalmanTracker, ASmallDronePassingUnderALargeOneKeepsItsOwnMotion) {
  // arena-6's tello1 under tello6: a drone of 34 px flies left under one of 76 px flying right;
  // for about 0.4 s the detector sees one box, about the large one's. Inside it the small one's
  // track keeps its own motion (the box says only that it lies within), and both keep their
  // identities when they part.
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    BoxWorldConfig world;
    world.seed = seed;
    world.duration_s = 2.4;
    BoxDrone small;
    small.size_px = 34.0;
    small.centre = [](double t) { return Vec2{340.0 - 50.0 * t, 100.0}; };
    BoxDrone large;
    large.size_px = 76.0;
    large.height = 1;
    large.centre = [](double t) { return Vec2{220.0 + 50.0 * t, 90.0}; };
    world.drones = {small, large};
    std::map<std::string, std::set<std::int64_t>> ids;  // before they meet, and after they part
    KalmanTracker tracker;
    for (const auto& window : boxworld::generate_box_world(world)) {
      const double t_s = static_cast<double>(window.t_us) * 1e-6;
      for (const Track& t : tracker.update(window.t_us, window.detections))
        for (const auto& [name, drone] : {std::pair{"small", &small}, {"large", &large}}) {
          const Vec2 c = drone->centre(t_s);
          const double cx = 0.5 * (t.box.x_min_px + t.box.x_max_px);
          const double cy = 0.5 * (t.box.y_min_px + t.box.y_max_px);
          if ((t_s < 0.3 || t_s > 1.9) && std::hypot(cx - c.x, cy - c.y) < 10.0)
            ids[name].insert(t.id);
        }
    }
    EXPECT_EQ(ids["small"].size(), 1u) << "seed " << seed;
    EXPECT_EQ(ids["large"].size(), 1u) << "seed " << seed;
    EXPECT_NE(ids["small"], ids["large"]) << "seed " << seed;
    EXPECT_EQ(tracker.identities(), 2) << "seed " << seed;
  }
}

TEST(KalmanTracker, ABoxHoldingAKeptBoxIsSharedWithItsDrone) {
  // A 40 px drone flying right over a 34 px one hovering: for 0.3 s the detector gives one box
  // of both and keeps a box for the small one inside it (RotorDetectorConfig::keep_hidden_us).
  // The large box is the large drone's and the small one's: the large drone's track keeps its
  // own size, and each drone its identity.
  KalmanTracker tracker;
  std::map<std::string, std::set<std::int64_t>> ids;
  double widest_large_px = 0.0;
  for (std::int64_t t_us = 20000; t_us <= 1600000; t_us += 20000) {
    const double t_s = static_cast<double>(t_us) * 1e-6;
    const double large_x = 120.0 + 100.0 * t_s;  // centre
    const ImageBox large{large_x - 20.0, 60.0, large_x + 20.0, 100.0};
    const ImageBox small{183.0, 83.0, 217.0, 117.0};
    std::vector<ScoredBox> boxes;
    const bool together = t_s >= 0.6 && t_s < 0.9;
    if (together) {
      boxes.push_back({t_us,
                       {std::min(large.x_min_px, small.x_min_px), large.y_min_px,
                        std::max(large.x_max_px, small.x_max_px), small.y_max_px},
                       1.0});
      boxes.push_back({t_us, small, 0.99});
    } else {
      boxes.push_back({t_us, large, 1.0});
      boxes.push_back({t_us, small, 0.99});
    }
    for (const Track& t : tracker.update(t_us, boxes)) {
      const double cx = 0.5 * (t.box.x_min_px + t.box.x_max_px);
      const double cy = 0.5 * (t.box.y_min_px + t.box.y_max_px);
      if (std::abs(cy - 100.0) < 6.0 && std::abs(cx - 200.0) < 6.0 && !together) {
        ids["small"].insert(t.id);
      } else if (std::abs(cx - large_x) < 12.0 && std::abs(cy - 80.0) < 12.0) {
        ids["large"].insert(t.id);
        if (together) widest_large_px = std::max(widest_large_px, t.box.x_max_px - t.box.x_min_px);
      }
    }
  }
  EXPECT_EQ(ids["small"].size(), 1u);
  EXPECT_EQ(ids["large"].size(), 1u);
  EXPECT_NE(ids["small"], ids["large"]);
  // Measured: 40 px wide at most; taken whole, the shared box made it 50.1 px.
  RecordProperty("widest_large_px", ::testing::PrintToString(widest_large_px));
  EXPECT_LE(widest_large_px, 46.0);
  EXPECT_EQ(tracker.identities(), 2);
}

/// One 40 px drone flying back and forth between (200, 200) and (320, 240) every 6 s.
BoxWorldConfig one_40px_drone(double duration_s) {
  BoxWorldConfig world;
  world.duration_s = duration_s;
  BoxDrone d;
  d.name = "drone";
  d.centre = back_and_forth({200, 200}, {320, 240}, 6.0);
  d.size_px = 40.0;
  world.drones = {d};
  return world;
}

TEST(KalmanTracker, ADroneFirstSeenInPiecesEndsWithOneIdentity) {
  // The detector gives a dim drone as three boxes of one score (its rotor discs apart) for
  // 0.4 s, then whole. The pieces become tracks (none is weaker than another: no ghosts); once
  // they have shared the whole drone's box for 0.6 s the oldest keeps its id, the others go.
  const BoxWorldConfig world = one_40px_drone(3.0);
  KalmanTracker tracker;
  std::vector<std::int64_t> last_ids;
  std::size_t most = 0;
  for (auto& window : boxworld::generate_box_world(world)) {
    if (window.t_us <= 400000 && !window.detections.empty()) {
      const ImageBox whole = window.detections.front().box;
      const double mx = 0.5 * (whole.x_min_px + whole.x_max_px);
      const double my = 0.5 * (whole.y_min_px + whole.y_max_px);
      window.detections = {
          {window.t_us, {whole.x_min_px, whole.y_min_px, mx - 1, my - 1}, 0.5, -1},
          {window.t_us, {mx + 1, whole.y_min_px, whole.x_max_px, my - 1}, 0.5, -1},
          {window.t_us, {whole.x_min_px, my + 1, whole.x_max_px, whole.y_max_px}, 0.5, -1}};
    }
    last_ids.clear();
    for (const Track& t : tracker.update(window.t_us, window.detections)) last_ids.push_back(t.id);
    most = std::max(most, last_ids.size());
  }
  EXPECT_EQ(most, 3u);  // the pieces were tracks
  EXPECT_EQ(last_ids.size(), 1u);
  EXPECT_GE(tracker.joined_tracks(), 1u);
}

TEST(KalmanTracker, ADroneInPiecesForItsFirstWindowsIsOneTrackSoon) {
  // The detector gives a drone coming into view as two boxes for its first 0.08 s (its rotors
  // seen apart), then whole: the two tracks, each seen on a box of its own only 4 windows, are
  // one drone 0.1 s after they share its box, not the 0.6 s that drones crossing may share one.
  const BoxWorldConfig world = one_40px_drone(1.0);
  const auto windows_with_two_after = [&](KalmanTrackerConfig config, std::int64_t from_us) {
    KalmanTracker tracker(config);
    int two = 0;
    for (auto& window : boxworld::generate_box_world(world)) {
      if (window.t_us <= 80000 && !window.detections.empty()) {
        const ImageBox whole = window.detections.front().box;
        const double my = 0.5 * (whole.y_min_px + whole.y_max_px);
        window.detections = {
            {window.t_us, {whole.x_min_px, whole.y_min_px, whole.x_max_px, my - 1}, 0.5, -1},
            {window.t_us, {whole.x_min_px, my + 1, whole.x_max_px, whole.y_max_px}, 0.5, -1}};
      }
      const auto reported = tracker.update(window.t_us, window.detections);
      two += window.t_us > from_us && reported.size() > 1;
    }
    return two;
  };
  KalmanTrackerConfig off;
  off.young_windows = 0;
  EXPECT_GT(windows_with_two_after(off, 200000), 10);
  EXPECT_EQ(windows_with_two_after({}, 200000), 0);
}

TEST(KalmanTracker, EmptyWindowsAndBadSettings) {
  KalmanTracker tracker;
  EXPECT_TRUE(tracker.update(0, {}).empty());
  EXPECT_TRUE(tracker.update(20000, {}).empty());
  EXPECT_THROW((void)tracker.update(10000, {}), ConfigError);
  KalmanTrackerConfig bad;
  bad.confirm_hits = 0;
  EXPECT_THROW(KalmanTracker{bad}, ConfigError);
  KalmanTrackerConfig no_share;
  no_share.whole_share = 0.0;
  EXPECT_THROW(KalmanTracker{no_share}, ConfigError);
  KalmanTrackerConfig stacked_sooner;
  stacked_sooner.stacked_one_drone_after_us = stacked_sooner.one_drone_after_us - 1;
  EXPECT_THROW(KalmanTracker{stacked_sooner}, ConfigError);
  bad = {};
  bad.forget_us = bad.coast_us - 1;
  EXPECT_THROW(KalmanTracker{bad}, ConfigError);
  bad = {};
  bad.gate_chi2 = -1.0;
  EXPECT_THROW(KalmanTracker{bad}, ConfigError);
  bad = {};
  bad.young_windows = -1;
  EXPECT_THROW(KalmanTracker{bad}, ConfigError);
}

TEST(KalmanTracker, ATrackIsReportedOnlyOnceConfirmed) {
  KalmanTracker tracker;
  const ScoredBox box{0, {100, 100, 130, 130}, 0.9, -1};
  for (int w = 0; w < 2; ++w) {
    ScoredBox at = box;
    at.t_us = w * 20000;
    EXPECT_TRUE(tracker.update(at.t_us, std::span(&at, 1)).empty());
  }
  ScoredBox third = box;
  third.t_us = 40000;
  const auto tracks = tracker.update(third.t_us, std::span(&third, 1));
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].id, 1);
  EXPECT_EQ(tracks[0].state, TrackState::kConfirmed);
  const auto coasting = tracker.update(60000, {});
  ASSERT_EQ(coasting.size(), 1u);
  EXPECT_EQ(coasting[0].state, TrackState::kCoasting);
  EXPECT_TRUE(tracker.update(600000, {}).empty());  // beyond coast_us: no longer reported
}

TEST(KalmanTracker, OfflineATracksTentativeWindowsAreGivenBackOnceConfirmed) {
  // A drone moving right, detected from window 0: live, its track starts at window 2 (its
  // confirmation); with history_us, windows 0 and 1 come back then, under its identity.
  for (const bool offline : {false, true}) {
    KalmanTrackerConfig config;
    config.history_us = offline ? kOfflineHistory_us : 0;
    KalmanTracker tracker(config);
    std::vector<PastTrack> history;
    for (int w = 0; w < 4; ++w) {
      const ScoredBox at{w * 20000, {100.0 + 3 * w, 100, 130.0 + 3 * w, 130}, 0.9, -1};
      const auto tracks = tracker.update(at.t_us, std::span(&at, 1));
      EXPECT_EQ(tracks.size(), w < 2 ? 0u : 1u) << w;
      for (const PastTrack& past : tracker.confirmed_history()) history.push_back(past);
    }
    if (!offline) {
      EXPECT_TRUE(history.empty());
      continue;
    }
    ASSERT_EQ(history.size(), 2u);
    for (int w = 0; w < 2; ++w) {
      const PastTrack& past = history[static_cast<std::size_t>(w)];
      EXPECT_EQ(past.t_us, w * 20000);
      EXPECT_EQ(past.track.id, 1);
      EXPECT_EQ(past.track.state, TrackState::kTentative);
      EXPECT_NEAR(past.track.box.x_min_px, 100.0 + 3 * w, 1.0);
    }
  }
  // A window missed before its confirmation: none older than the span comes back.
  KalmanTrackerConfig short_span;
  short_span.history_us = 50000;
  KalmanTracker tracker(short_span);
  for (const int w : {0, 1, 3}) {
    const ScoredBox at{w * 20000, {100.0 + 3 * w, 100, 130.0 + 3 * w, 130}, 0.9, -1};
    (void)tracker.update(at.t_us, std::span(&at, 1));
    if (w == 1) (void)tracker.update(40000, {});
  }
  ASSERT_EQ(tracker.confirmed_history().size(), 1u);
  EXPECT_EQ(tracker.confirmed_history()[0].t_us, 20000);
  KalmanTrackerConfig bad;
  bad.history_us = -1;
  EXPECT_THROW(KalmanTracker{bad}, ConfigError);
}

TEST(KalmanTracker, ADroneLeavingTheImageIsNotReportedBeyondItsEdge) {
  // A drone flies out over the image's bottom edge at 150 px/s; its boxes, clipped to the image,
  // shrink until the detector loses it. The coasting track goes on beyond the edge, where no
  // drone can be seen: with the image's size known it is not reported there, and no reported
  // box reaches beyond the image. Without the size, it is reported for coast_us, off the image.
  const auto run = [](SensorGeometry sensor) {
    KalmanTrackerConfig config;
    config.sensor = sensor;
    KalmanTracker tracker(config);
    int reported_after_loss = 0;
    double lowest_edge_px = 0.0;
    for (std::int64_t w = 0; w < 60; ++w) {
      const std::int64_t t_us = w * 20000;
      const double centre_y = 380.0 + 150.0 * static_cast<double>(t_us) * 1e-6;
      ImageBox b{300.0, centre_y - 25.0, 350.0, std::min(480.0, centre_y + 25.0)};
      std::vector<ScoredBox> seen;
      if (b.y_max_px - b.y_min_px >= 10.0) seen.push_back({t_us, b, 0.9, -1});
      for (const Track& t : tracker.update(t_us, seen)) {
        lowest_edge_px = std::max(lowest_edge_px, t.box.y_max_px);
        reported_after_loss += seen.empty();
      }
    }
    return std::pair{reported_after_loss, lowest_edge_px};
  };
  const auto [known_after, known_edge_px] = run({640, 480});
  EXPECT_LE(known_after, 4);
  EXPECT_LE(known_edge_px, 480.0);
  const auto [unknown_after, unknown_edge_px] = run({});
  EXPECT_GE(unknown_after, 10);
  EXPECT_GT(unknown_edge_px, 480.0);
  // Out over the left edge, the image's edge at 0 is known without a size.
  KalmanTracker tracker;
  int reported_off_left = 0;
  for (std::int64_t w = 0; w < 60; ++w) {
    const std::int64_t t_us = w * 20000;
    const double centre_x = 60.0 - 150.0 * static_cast<double>(t_us) * 1e-6;
    const ImageBox b{std::max(0.0, centre_x - 25.0), 200.0, centre_x + 25.0, 250.0};
    std::vector<ScoredBox> seen;
    if (b.x_max_px - b.x_min_px >= 10.0) seen.push_back({t_us, b, 0.9, -1});
    for (const Track& t : tracker.update(t_us, seen)) {
      reported_off_left += seen.empty();
      EXPECT_GE(t.box.x_min_px, 0.0);
    }
  }
  EXPECT_LE(reported_off_left, 4);
  EXPECT_THROW(KalmanTracker(KalmanTrackerConfig{.min_in_view = 1.5}), ConfigError);
}

TEST(KalmanTracker, ADroneBackIntoViewOverTheEdgeKeepsItsIdentity) {
  // arena-6's tello5: a drone flies out over the bottom edge, and 0.9 s later comes back in
  // over it 80 px further left. Meanwhile another drone hovers inside the image, with weak small
  // boxes of its parts beside it now and then. The track of the drone out of view takes none of
  // them (a drone coming back comes over an edge), and is found again when it does, its speed
  // not read from the jump between where it went out and where it comes in; nor from its first
  // boxes back, which a CNN draws of the part it sees, jumping from side to side (`partial`).
  for (const auto& [with_pieces, partial] :
       {std::pair{false, false}, std::pair{true, false}, std::pair{false, true}}) {
    KalmanTrackerConfig config;
    config.sensor = {640, 480};
    KalmanTracker tracker(config);
    std::set<std::int64_t> outer_ids;  // of the tracks on the outer drone
    std::int64_t outer_id = 0;         // its first
    int outer_id_deep_inside = 0;      // windows its track is reported away from it, inside
    double fastest_back_px_s = 0.0;    // its track's sideways speed once back in view
    for (std::int64_t w = 0; w < 110; ++w) {
      const std::int64_t t_us = w * 20000;
      const double t_s = static_cast<double>(t_us) * 1e-6;
      std::vector<ScoredBox> seen;
      // Out at 150 px/s (gone by 0.9 s), back in from 1.8 s.
      const double out_y = t_s < 1.3 ? 420.0 + 150.0 * t_s : 510.0 - 150.0 * (t_s - 1.8);
      const double out_x = t_s < 1.3 ? 300.0 : 220.0;
      ImageBox outer{out_x - 25.0, out_y - 25.0, out_x + 25.0, std::min(480.0, out_y + 25.0)};
      if (partial && t_s >= 1.8 && outer.y_max_px - outer.y_min_px < 30.0) {
        outer.x_min_px += w % 2 == 0 ? 0.0 : 18.0;  // its left part, then its right part
        outer.x_max_px = outer.x_min_px + 32.0;
      }
      if (outer.y_max_px - outer.y_min_px >= 6.0) seen.push_back({t_us, outer, 0.9, -1});
      seen.push_back({t_us, {250.0, 280.0, 300.0, 330.0}, 0.95, -1});  // hovering
      if (with_pieces && w % 3 == 0) seen.push_back({t_us, {262.0, 335.0, 276.0, 341.0}, 0.12, -1});
      for (const Track& t : tracker.update(t_us, seen)) {
        const double cx = 0.5 * (t.box.x_min_px + t.box.x_max_px);
        const double cy = 0.5 * (t.box.y_min_px + t.box.y_max_px);
        if (std::abs(cx - out_x) < 12.0 && cy > 400.0) {
          outer_ids.insert(t.id);
          if (outer_id == 0) outer_id = t.id;
        }
        outer_id_deep_inside += t.id == outer_id && cy < 380.0;
        if (t.id == outer_id && t_s >= 1.8)
          fastest_back_px_s = std::max(fastest_back_px_s, std::abs(t.vx_px_per_s));
      }
    }
    // It comes straight up; its part boxes jumping sideways read as speed for a few windows.
    EXPECT_LT(fastest_back_px_s, partial ? 700.0 : 400.0)
        << "pieces " << with_pieces << ", partial " << partial;
    EXPECT_EQ(outer_ids.size(), 1u) << "pieces " << with_pieces << ", partial " << partial;
    EXPECT_EQ(outer_id_deep_inside, 0) << "pieces " << with_pieces << ", partial " << partial;
    EXPECT_EQ(tracker.identities(), 2) << "pieces " << with_pieces << ", partial " << partial;
  }
}

}  // namespace
}  // namespace evmocap::mot
