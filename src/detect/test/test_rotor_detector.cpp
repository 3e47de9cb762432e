#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <functional>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "rotor_stream.hpp"

namespace evmocap::detect {
namespace {

struct Box {
  double x_min, y_min, x_max, y_max;
};

double iou(const Box& a, const Box& b) {
  const double w = std::min(a.x_max, b.x_max) - std::max(a.x_min, b.x_min);
  const double h = std::min(a.y_max, b.y_max) - std::max(a.y_min, b.y_min);
  if (w <= 0.0 || h <= 0.0) return 0.0;
  const double inter = w * h;
  return inter / ((a.x_max - a.x_min) * (a.y_max - a.y_min) +
                  (b.x_max - b.x_min) * (b.y_max - b.y_min) - inter);
}

/// The simulator's boxes of drones mostly in view, by time.
struct Boxes final : sim::GroundTruthSink {
  std::map<std::int64_t, std::vector<Box>> by_time;
  void on_pose(double, std::size_t, const RigidTransform&, const RigidTransform&) override {}
  void on_led(double, std::size_t, int, const Eigen::Vector2d&, bool) override {}
  void on_box(double t_s, std::size_t, const sim::BoxTruth& box) override {
    auto& list = by_time[std::llround(t_s * 1e6)];
    if (box.in_image && box.visible_fraction >= 0.5)
      list.push_back({box.x_min_px, box.y_min_px, box.x_max_px, box.y_max_px});
  }
};

struct Score {
  std::size_t true_positives{0}, detections{0}, truths{0};
  [[nodiscard]] double precision() const {
    return detections ? static_cast<double>(true_positives) / static_cast<double>(detections) : 1;
  }
  [[nodiscard]] double recall() const {
    return truths ? static_cast<double>(true_positives) / static_cast<double>(truths) : 1;
  }
};

std::ostream& operator<<(std::ostream& out, const Score& s) {
  return out << "precision " << s.precision() << ", recall " << s.recall() << " ("
             << s.true_positives << " of " << s.detections << " detections, " << s.truths
             << " boxes)";
}

/// Detections against boxes at their windows' ends (greedy matching by score at IoU 0.5), after
/// the first `warm_up_s`.
Score scored(const std::map<std::int64_t, std::vector<Detection>>& found,
             const std::map<std::int64_t, std::vector<Box>>& by_time, double warm_up_s) {
  Score score;
  for (const auto& [t_us, truths] : by_time) {
    if (static_cast<double>(t_us) * 1e-6 < warm_up_s || t_us % 20000 != 0) continue;
    const auto it = found.find(t_us);
    const std::vector<Detection> none;
    const std::vector<Detection>& detections = it == found.end() ? none : it->second;
    std::vector<bool> taken(truths.size(), false);
    for (const Detection& d : detections) {
      const Box box{d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px};
      double best = 0.5;
      std::size_t match = truths.size();
      for (std::size_t i = 0; i < truths.size(); ++i)
        if (!taken[i] && iou(box, truths[i]) >= best) {
          best = iou(box, truths[i]);
          match = i;
        }
      if (match < truths.size()) {
        taken[match] = true;
        ++score.true_positives;
      }
    }
    score.detections += detections.size();
    score.truths += truths.size();
  }
  return score;
}

/// Runs `scenario` for `duration_s` and scores the detector's windows against the boxes at
/// their ends (greedy matching by score at IoU 0.5), after the first `warm_up_s`.
Score run(const std::string& scenario_name, double duration_s, double warm_up_s) {
  sim::Scenario scenario =
      sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) + "/" + scenario_name + ".yaml");
  scenario.duration_s = duration_s;
  sim::Simulator simulator(std::move(scenario));
  RotorDetectorConfig config;
  config.sensor = simulator.geometry();
  RotorDetector detector(config);
  std::map<std::int64_t, std::vector<Detection>> found;
  const auto keep = [&](std::int64_t t_end_us, std::span<const Detection> d, std::size_t) {
    found[t_end_us].assign(d.begin(), d.end());
  };
  Boxes boxes;
  simulator.run([&](EventSpan batch) { detector.push(batch, keep); }, &boxes);
  detector.flush(keep);
  return scored(found, boxes.by_time, warm_up_s);
}

TEST(RotorDetector, FindsTheSixDronesOfTheMarkerlessArena) {
  // Measured: precision 0.985, recall 0.985 (without a box kept for a drone under one of about
  // its size: 0.977 and 0.977; without the boxes kept for hidden drones at all: 1.0 and 0.947).
  // Without cutting long clusters at their valleys: 0.95 and 0.84.
  const Score score = run("arena-6-markerless", 1.0, 0.1);
  RecordProperty("precision", ::testing::PrintToString(score.precision()));
  RecordProperty("recall", ::testing::PrintToString(score.recall()));
  EXPECT_GT(score.truths, 200u);
  EXPECT_GE(score.precision(), 0.98) << score;
  EXPECT_GE(score.recall(), 0.98) << score;
}

TEST(RotorDetector, HoveringDronesWithFewBodyEventsAreFound) {
  // Three drones hovering (drifting 2 cm): their bodies make few events, their rotors spin.
  const Score score = run("arena-3-markerless-hover", 1.0, 0.1);
  EXPECT_GT(score.truths, 130u);
  EXPECT_GE(score.precision(), 0.98) << score;
  EXPECT_GE(score.recall(), 0.98) << score;
}

TEST(RotorDetector, LowLightCostsSomePrecision) {
  // 20 lux: slower photoreceptors and more shot noise. Measured on this first second: precision
  // 1.0, recall 1.0; on 4 s 1.0 and 0.99 (docs/detect.md). Before a cut had to leave parts as
  // long as wide (drones, not halves of one): 0.90 and 0.98.
  const Score score = run("arena-3-markerless-lowlight", 1.0, 0.1);
  RecordProperty("precision", ::testing::PrintToString(score.precision()));
  RecordProperty("recall", ::testing::PrintToString(score.recall()));
  EXPECT_GT(score.truths, 130u);
  EXPECT_GE(score.precision(), 0.95) << score;
  EXPECT_GE(score.recall(), 0.95) << score;
}

/// The rotor detector's boxes per window end on a second generator's stream.
std::map<std::int64_t, std::vector<Detection>> detected(
    const test::RotorStream& stream, bool box_from_late_half = false,
    std::int64_t keep_hidden_us = RotorDetectorConfig{}.keep_hidden_us) {
  RotorDetectorConfig config;
  config.sensor = stream.sensor;
  config.box_from_late_half = box_from_late_half;
  config.keep_hidden_us = keep_hidden_us;
  RotorDetector detector(config);
  std::map<std::int64_t, std::vector<Detection>> found;
  const auto keep = [&](std::int64_t t_end_us, std::span<const Detection> d, std::size_t) {
    found[t_end_us].assign(d.begin(), d.end());
  };
  detector.push(stream.events, keep);
  detector.flush(keep);
  return found;
}

/// The rotor detector on the second generator's streams of `options`, seeds 1-3, scored after
/// the first 0.1 s.
Score second_generator_score(const test::RotorStreamOptions& options) {
  Score total;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const test::RotorStream stream = test::rotor_stream(seed, options);
    const std::map<std::int64_t, std::vector<Detection>> found = detected(stream);
    std::map<std::int64_t, std::vector<Box>> truths;
    for (const auto& [t_us, boxes] : stream.boxes)
      for (const ImageBox& b : boxes)
        truths[t_us].push_back({b.x_min_px, b.y_min_px, b.x_max_px, b.y_max_px});
    const Score score = scored(found, truths, 0.1);
    total.true_positives += score.true_positives;
    total.detections += score.detections;
    total.truths += score.truths;
  }
  return total;
}

TEST(RotorDetector, HoldsOnASecondGeneratorsDronesOfOtherSizesBladesAndSpeeds) {
  // rotor_stream.hpp: drones drawn straight into events, 2 or 3 blades at 80-300 rev/s, discs of
  // 4-14 px (boxes of 20-60 px), dead pixels, per-pixel latency, a sweeping shadow and noise.
  const Score total = second_generator_score({});
  // Measured: precision 1.0, recall 1.0. Cutting a small drone's box at the valley of votes
  // between its rotors (its hub), with no check that the parts are drone-sized: 0.87 and 0.95.
  RecordProperty("precision", ::testing::PrintToString(total.precision()));
  RecordProperty("recall", ::testing::PrintToString(total.recall()));
  EXPECT_GE(total.precision(), 0.97) << total;
  EXPECT_GE(total.recall(), 0.97) << total;
}

TEST(RotorDetector, HoldsOnTheSecondGeneratorsHarderStreams) {
  // Hexacopters, two drones whose paths cross (one passes over the other), a textured floor
  // under a shaking camera, 40 hot pixels blinking at 150-1500 Hz and 5 Hz of noise a pixel;
  // 1 s, seeds 1-3.
  const Score total = second_generator_score(test::harder_rotor_stream(5, 1.0));
  // Measured: precision 0.983, recall 0.983. With one box for the crossing pair while one is
  // over the other: 0.980 and 0.931. Without the voting-pixel rule, hot pixels grew boxes: 0.951
  // and 0.902.
  RecordProperty("precision", ::testing::PrintToString(total.precision()));
  RecordProperty("recall", ::testing::PrintToString(total.recall()));
  EXPECT_GE(total.precision(), 0.97) << total;
  EXPECT_GE(total.recall(), 0.97) << total;
}

TEST(RotorDetector, TwoDronesOfOneSizePassingOverEachOtherAreTwoBoxesAgainSoon) {
  // The second generator's crossing pair alone: two drones of about one size (discs of 6-12 px)
  // whose centres pass 3-8 px apart, one over the other, at 80-120 px/s each; seeds 1-8, 1 s.
  test::RotorStreamOptions options;
  options.drones = 0;
  options.crossing = true;
  options.duration_s = 1.0;
  Score total;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    const test::RotorStream stream = test::rotor_stream(seed, options);
    std::map<std::int64_t, std::vector<Box>> truths;
    for (const auto& [t_us, boxes] : stream.boxes)
      for (const ImageBox& b : boxes)
        truths[t_us].push_back({b.x_min_px, b.y_min_px, b.x_max_px, b.y_max_px});
    const Score score = scored(detected(stream), truths, 0.1);
    total.true_positives += score.true_positives;
    total.detections += score.detections;
    total.truths += score.truths;
  }
  // Measured: precision 0.982, recall 0.969. With one box for both while they overlap and the
  // cluster's box for the one coming out: 0.946 and 0.903.
  RecordProperty("precision", ::testing::PrintToString(total.precision()));
  RecordProperty("recall", ::testing::PrintToString(total.recall()));
  EXPECT_GE(total.precision(), 0.97) << total;
  EXPECT_GE(total.recall(), 0.96) << total;
}

/// Drones at 250-400 px/s (arena-6's fastest flies 330 px/s) sweep 5-8 px of their path in a
/// 20 ms window: the mean IoU of each true box's best detection, and the share found at 0.5.
std::pair<double, double> fast_drone_boxes(bool box_from_late_half) {
  test::RotorStreamOptions options;
  options.drones = 4;
  options.min_speed_px_s = 250.0;
  options.max_speed_px_s = 400.0;
  double iou_sum = 0.0;
  std::size_t truths = 0;
  std::size_t found_at_half = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const test::RotorStream stream = test::rotor_stream(seed, options);
    std::map<std::int64_t, std::vector<Detection>> found = detected(stream, box_from_late_half);
    for (const auto& [t_us, boxes] : stream.boxes) {
      if (t_us < 100000) continue;
      for (const ImageBox& b : boxes) {
        double best = 0.0;
        for (const Detection& d : found[t_us])
          best = std::max(best, iou({d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px},
                                    {b.x_min_px, b.y_min_px, b.x_max_px, b.y_max_px}));
        iou_sum += best;
        found_at_half += best >= 0.5;
        ++truths;
      }
    }
  }
  return {iou_sum / static_cast<double>(truths),
          static_cast<double>(found_at_half) / static_cast<double>(truths)};
}

TEST(RotorDetector, AFastDronesBoxFromTheWindowsLateHalfIsNotSmearedAlongItsPath) {
  const auto [whole_iou, whole_recall] = fast_drone_boxes(false);
  const auto [late_iou, late_recall] = fast_drone_boxes(true);
  // Measured: mean IoU 0.681 and recall 0.984 over the whole window; 0.730 and 0.993 from its
  // second half.
  RecordProperty("mean_iou_whole_window", ::testing::PrintToString(whole_iou));
  RecordProperty("mean_iou_late_half", ::testing::PrintToString(late_iou));
  EXPECT_GE(whole_recall, 0.97);
  EXPECT_GE(late_iou, whole_iou + 0.03);
  EXPECT_GE(late_recall, 0.99);
}

/// A large drone (a 56 px box) hovering at the sensor's middle and a small one (21 px) flying
/// under it at 100 px/s, its box inside the large one's for about 0.35 s. From `vanish_at_s` on
/// the small drone is gone.
test::RotorStream under_a_large_drone(std::uint64_t seed, double vanish_at_s = 1e9) {
  test::RotorStreamOptions options;
  options.drones = 0;
  options.duration_s = 2.0;
  options.given.push_back({320.0, 240.0, 3.0, -2.0, 21.0, 13.0, 2, 4, 160.0, 0.3});
  options.given.push_back({190.0, 240.0 + static_cast<double>(seed % 3) * 3.0 - 3.0, 100.0, 0.0,
                           7.5, 5.0, 3, 4, 210.0, 1.1});
  options.given.back().until_s = vanish_at_s;
  test::RotorStream stream = test::rotor_stream(seed, options);
  return stream;
}

/// Whether a box of the window ending at `t_us` overlaps `truth` by IoU 0.5 or more.
bool found_at_half_iou(const std::map<std::int64_t, std::vector<Detection>>& found,
                       std::int64_t t_us, const ImageBox& truth) {
  const auto it = found.find(t_us);
  if (it == found.end()) return false;
  return std::any_of(it->second.begin(), it->second.end(), [&](const Detection& d) {
    return iou({d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px},
               {truth.x_min_px, truth.y_min_px, truth.x_max_px, truth.y_max_px}) >= 0.5;
  });
}

/// Under a large drone (under_a_large_drone, seeds 1-3): the share of windows with the small
/// drone's box inside the large one's where it is found at IoU 0.5, and the score of all boxes.
std::pair<double, Score> small_drone_under_a_large_one(std::int64_t keep_hidden_us) {
  std::size_t under = 0;
  std::size_t found_under = 0;
  Score total;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const test::RotorStream stream = under_a_large_drone(seed);
    const std::map<std::int64_t, std::vector<Detection>> found =
        detected(stream, false, keep_hidden_us);
    std::map<std::int64_t, std::vector<Box>> truths;
    for (const auto& [t_us, boxes] : stream.boxes) {
      for (const ImageBox& b : boxes)
        truths[t_us].push_back({b.x_min_px, b.y_min_px, b.x_max_px, b.y_max_px});
      if (boxes.size() < 2) continue;
      const ImageBox& large = boxes[boxes.size() - 2];
      const ImageBox& small = boxes.back();
      if (intersection_area_px2(small, large) < 0.9 * small.area_px2()) continue;
      ++under;
      found_under += found_at_half_iou(found, t_us, small) ? 1u : 0u;
    }
    const Score score = scored(found, truths, 0.1);
    total.true_positives += score.true_positives;
    total.detections += score.detections;
    total.truths += score.truths;
  }
  EXPECT_GT(under, 30u);
  return {static_cast<double>(found_under) / static_cast<double>(std::max<std::size_t>(under, 1)),
          total};
}

TEST(RotorDetector, ASmallDroneUnderALargeOneKeepsABoxOfItsOwn) {
  // While its box lies inside the large one's, the small drone's rotors are in the large one's
  // cluster: one box, unless the detector keeps the box it knew, moved at its last speed.
  const auto [kept_share, kept] = small_drone_under_a_large_one(1'000'000);
  const auto [plain_share, plain] = small_drone_under_a_large_one(0);
  // Measured: found in every such window kept (1.0), in none not (0.0); precision 1.0, recall
  // 0.984 over the streams kept.
  RecordProperty("found_under_share", ::testing::PrintToString(kept_share));
  RecordProperty("found_under_share_not_kept", ::testing::PrintToString(plain_share));
  RecordProperty("precision", ::testing::PrintToString(kept.precision()));
  RecordProperty("recall", ::testing::PrintToString(kept.recall()));
  EXPECT_GE(kept_share, 0.9);
  EXPECT_LE(plain_share, 0.5);
  EXPECT_GE(kept.precision(), 0.97) << kept;
  EXPECT_GE(kept.recall(), plain.recall()) << kept << " " << plain;
}

TEST(RotorDetector, ADroneBrushingPastAHoveringOneKeepsItsOwnSize) {
  // A 40 px drone flies past a hovering 34 px one, their boxes just touching: the cluster they
  // make is parted between the boxes they had. The moving drone's box must not take the hovering
  // one's edge cells and then, anchored there, stretch along its path window after window.
  std::size_t passing = 0;
  std::size_t found_passing = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    test::RotorStreamOptions options;
    options.drones = 0;
    options.duration_s = 1.0;
    const double touch_px = 0.5 + static_cast<double>(seed);  // how far their boxes overlap
    options.given.push_back({300.0, 260.0, 0.0, 0.0, 13.0, 7.8, 2, 4, 170.0, 0.4});
    options.given.push_back(
        {150.0, 260.0 - 17.0 - 20.0 + touch_px, 330.0, 0.0, 15.0, 9.4, 2, 4, 190.0, 1.3});
    const test::RotorStream stream = test::rotor_stream(seed, options);
    const std::map<std::int64_t, std::vector<Detection>> found = detected(stream);
    for (const auto& [t_us, boxes] : stream.boxes) {
      if (boxes.size() < 2) continue;
      const ImageBox& hovering = boxes[0];
      const ImageBox& moving = boxes[1];
      // From when it reaches the hovering drone to 0.15 s after it left it.
      if (moving.x_max_px < hovering.x_min_px || moving.x_min_px > hovering.x_max_px + 50.0)
        continue;
      ++passing;
      found_passing += found_at_half_iou(found, t_us, moving) ? 1u : 0u;
    }
  }
  const double share = static_cast<double>(found_passing) / static_cast<double>(passing);
  // Measured: 1.0; parting by each box's longer side, 0.83.
  RecordProperty("found_passing_share", ::testing::PrintToString(share));
  EXPECT_GT(passing, 40u);
  EXPECT_GE(share, 0.9);
}

TEST(RotorDetector, ADroneGoneUnderALargeOneIsNotKeptForLong) {
  // Its rotors stop while it is under the large drone: its kept box ends within keep_hidden_us.
  const std::int64_t keep_hidden_us = 1'000'000;
  const test::RotorStream stream = under_a_large_drone(1, 1.3);
  const std::map<std::int64_t, std::vector<Detection>> found =
      detected(stream, false, keep_hidden_us);
  std::int64_t last_small_us = 0;
  for (const auto& [t_us, boxes] : found)
    for (const Detection& d : boxes)
      if (d.x_max_px - d.x_min_px < 30.0 &&
          std::abs(0.5 * (d.y_min_px + d.y_max_px) - 240.0) < 12 &&
          std::abs(0.5 * (d.x_min_px + d.x_max_px) - 320.0) < 40.0)
        last_small_us = std::max(last_small_us, t_us);
  EXPECT_GT(last_small_us, 1200000);
  EXPECT_LE(last_small_us, 1300000 + keep_hidden_us + 20000);
}

TEST(RotorDetector, MovingEdgesAndNoiseWithoutRotorsGiveNoBox) {
  // A bar sweeping across the sensor (every pixel it passes goes OFF then ON once) and random
  // noise events: no period repeats, so no box.
  const SensorGeometry sensor{320, 240};
  std::vector<Event> events;
  std::mt19937_64 random(3);
  std::uniform_int_distribution<int> x(0, 319);
  std::uniform_int_distribution<int> y(0, 239);
  for (std::int64_t t = 0; t < 200000; t += 100) {
    const auto column = static_cast<std::uint16_t>(t / 1000);
    for (std::uint16_t row = 0; row < 240; row += 2) {
      events.push_back({t, column, row, kOff});
      events.push_back({t + 50, column, row, kOn});
    }
    for (int k = 0; k < 20; ++k)
      events.push_back({t + 60, static_cast<std::uint16_t>(x(random)),
                        static_cast<std::uint16_t>(y(random)),
                        static_cast<std::uint8_t>(random() % 2)});
  }
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  RotorDetectorConfig config;
  config.sensor = sensor;
  RotorDetector detector(config);
  std::size_t boxes = 0;
  std::size_t windows = 0;
  const auto count = [&](std::int64_t, std::span<const Detection> d, std::size_t) {
    boxes += d.size();
    ++windows;
  };
  detector.push(events, count);
  detector.flush(count);
  EXPECT_EQ(windows, 10u);
  EXPECT_EQ(boxes, 0u);
}

/// The rotor detector's boxes of the last window it closed on `events`.
std::vector<Detection> last_window_boxes(SensorGeometry sensor, std::span<const Event> events) {
  RotorDetectorConfig config;
  config.sensor = sensor;
  RotorDetector detector(config);
  std::vector<Detection> last;
  detector.push(events, [&](std::int64_t, std::span<const Detection> d, std::size_t) {
    last.assign(d.begin(), d.end());
  });
  return last;
}

TEST(RotorDetector, ASpinningRotorIsOneBoxClippedToTheSensor) {
  // A rotor disc of radius 8 px at the sensor's corner, its two blades passing every 2 ms
  // (250 rev/s): one box, inside the sensor, around the disc's visible part.
  const SensorGeometry sensor{64, 48};
  std::vector<Event> events;
  for (std::int64_t t = 0; t < 100000; t += 50) {
    const double blade = 2.0 * std::numbers::pi * 250.0 * static_cast<double>(t) * 1e-6;
    for (int dy = -8; dy <= 8; ++dy)
      for (int dx = -8; dx <= 8; ++dx) {
        if (dx * dx + dy * dy > 64 || dx < 0 || dy < 0) continue;
        // The blade (two of them, opposite) covers the pixel's angle for a tenth of a turn.
        const double angle = std::atan2(dy, dx);
        const double phase = std::fmod(blade - angle + 8.0 * std::numbers::pi, std::numbers::pi);
        const double previous = std::fmod(
            blade - 2.0 * std::numbers::pi * 250.0 * 50e-6 - angle + 8.0 * std::numbers::pi,
            std::numbers::pi);
        const bool covered = phase < 0.1 * std::numbers::pi;
        const bool was_covered = previous < 0.1 * std::numbers::pi;
        if (covered != was_covered)
          events.push_back({t, static_cast<std::uint16_t>(dx), static_cast<std::uint16_t>(dy),
                            covered ? kOff : kOn});
      }
  }
  const std::vector<Detection> last = last_window_boxes(sensor, events);
  ASSERT_EQ(last.size(), 1u);
  EXPECT_GE(last[0].x_min_px, 0.0);
  EXPECT_GE(last[0].y_min_px, 0.0);
  EXPECT_LE(last[0].x_max_px, 13.0);
  EXPECT_LE(last[0].y_max_px, 13.0);
  EXPECT_GE(last[0].x_max_px, 7.0);
  EXPECT_GT(last[0].score, 0.3);
}

/// Events of two-bladed rotor discs spinning at 250 rev/s, each pixel of a disc of radius 8 px
/// centred at `centres(t_us)` that lies on the sensor, for `duration_us`.
std::vector<Event> spinning_discs(
    SensorGeometry sensor,
    const std::function<std::vector<std::pair<int, int>>(std::int64_t)>& centres,
    std::int64_t duration_us = 100000) {
  std::vector<Event> events;
  const double turn = 2.0 * std::numbers::pi * 250.0;
  for (std::int64_t t = 0; t < duration_us; t += 50) {
    const double blade = turn * static_cast<double>(t) * 1e-6;
    for (const auto& [cx, cy] : centres(t))
      for (int dy = -8; dy <= 8; ++dy)
        for (int dx = -8; dx <= 8; ++dx) {
          const int x = cx + dx;
          const int y = cy + dy;
          if (dx * dx + dy * dy > 64 || x < 0 || y < 0 || x >= sensor.width || y >= sensor.height)
            continue;
          const double angle = std::atan2(dy, dx);
          const double phase = std::fmod(blade - angle + 8.0 * std::numbers::pi, std::numbers::pi);
          const double previous =
              std::fmod(blade - turn * 50e-6 - angle + 8.0 * std::numbers::pi, std::numbers::pi);
          const bool covered = phase < 0.1 * std::numbers::pi;
          if (covered != (previous < 0.1 * std::numbers::pi))
            events.push_back({t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                              covered ? kOff : kOn});
        }
  }
  return events;
}

TEST(RotorDetector, ABlinkingLedAloneMakesNoBoxAndScoresAreVotesPer20ms) {
  // A drone whose blades are as bright as the floor shows only its LEDs: a 4 x 4 px spot
  // blinking at 700 Hz gives about 220 votes in 20 ms, a score of 0.2, and no box; a rotor disc
  // gives a box, and its score does not depend on the window.
  const SensorGeometry sensor{64, 48};
  std::vector<Event> led;
  for (std::int64_t t = 0; t < 100000; t += 714)
    for (int y = 30; y < 34; ++y)
      for (int x = 30; x < 34; ++x)
        led.push_back({t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                       (t / 714) % 2 == 0 ? kOn : kOff});
  EXPECT_TRUE(last_window_boxes(sensor, led).empty());
  RotorDetectorConfig config;
  config.sensor = sensor;
  config.min_score = 0.1;
  RotorDetector permissive(config);
  std::vector<Detection> last;
  permissive.push(led, [&](std::int64_t, std::span<const Detection> d, std::size_t) {
    last.assign(d.begin(), d.end());
  });
  ASSERT_EQ(last.size(), 1u);
  EXPECT_LT(last[0].score, 0.3);

  const std::vector<Event> disc = spinning_discs(sensor, [](std::int64_t) {
    return std::vector<std::pair<int, int>>{{24, 24}};
  });
  std::vector<double> scores;
  for (const std::int64_t window_us : {10000, 20000}) {
    config.window_us = window_us;
    config.min_score = 0.3;
    RotorDetector detector(config);
    double score = 0.0;
    detector.push(disc, [&](std::int64_t, std::span<const Detection> d, std::size_t) {
      if (!d.empty()) score = d[0].score;
    });
    scores.push_back(score);
  }
  EXPECT_GT(scores[1], 0.3);
  EXPECT_NEAR(scores[0], scores[1], 0.05);
}

TEST(RotorDetector, HotPixelsMakeNoBoxAndDoNotGrowADronesBox) {
  // A rotor disc at (24, 24), 8 px in radius; a hot pixel 10 px to its right (within the gap
  // that joins a drone's discs) and two more close together in a corner, each blinking on its
  // own at 500 Hz: periods that repeat, as a rotor's do, but from one pixel.
  const SensorGeometry sensor{64, 48};
  std::vector<Event> events = spinning_discs(sensor, [](std::int64_t) {
    return std::vector<std::pair<int, int>>{{24, 24}};
  });
  for (std::int64_t t = 0; t < 100000; t += 1000)
    for (const auto& [x, y] : {std::pair<int, int>{42, 24}, {55, 5}, {58, 8}})
      events.push_back({t + 3, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                        (t / 1000) % 2 == 0 ? kOff : kOn});
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  const std::vector<Detection> last = last_window_boxes(sensor, events);
  ASSERT_EQ(last.size(), 1u);
  // The disc's cells end at x = 36 (the box at 37, its margin); the hot pixel's cell would
  // put it at 45.
  EXPECT_LE(last[0].x_max_px, 38.0) << "the hot pixel at x = 42 joined the disc's box";
  EXPECT_GE(last[0].x_max_px, 32.0);
}

TEST(RotorDetector, ADronePartlyOutOfTheImageIsOneBoxNotCutAcrossTheEdge) {
  // A drone half out at the left edge: two of its rotor discs seen, one above the other, a
  // narrow tall cluster with a valley of votes between them. In the image's middle that shape is
  // two drones side by side; at the edge it is one cut short.
  const SensorGeometry sensor{64, 64};
  RotorDetectorConfig config;
  config.sensor = sensor;
  const auto boxes_of = [&](const std::vector<Event>& events) {
    RotorDetector detector(config);
    std::vector<Detection> last;
    detector.push(events, [&](std::int64_t, std::span<const Detection> d, std::size_t) {
      last.assign(d.begin(), d.end());
    });
    return last;
  };
  const std::vector<Detection> at_edge = boxes_of(spinning_discs(sensor, [](std::int64_t) {
    return std::vector<std::pair<int, int>>{{2, 12}, {2, 42}};
  }));
  ASSERT_EQ(at_edge.size(), 1u);
  EXPECT_LE(at_edge[0].y_min_px, 6.0);
  EXPECT_GE(at_edge[0].y_max_px, 48.0);
  // The same pair away from the edge and turned on its side would be cut: the cut still works
  // inside the image.
  EXPECT_EQ(boxes_of(spinning_discs(sensor,
                                    [](std::int64_t) {
                                      return std::vector<std::pair<int, int>>{{14, 30}, {44, 30}};
                                    }))
                .size(),
            2u);
}

TEST(RotorDetector, DronesSeenApartStayTwoBoxesWhenTheyTouch) {
  // Two small drones (one rotor disc each, 16 px) 40 px apart for 0.6 s, then the second comes
  // diagonally to touch the first: one cluster as square as a drone, which no cut parts. The
  // boxes of the windows before part it.
  const SensorGeometry sensor{96, 96};
  const auto centres = [](std::int64_t t_us) {
    const double approach = std::clamp((static_cast<double>(t_us) - 600000.0) / 300000.0, 0.0, 1.0);
    const int offset = static_cast<int>(std::lround(40.0 - 26.0 * approach));
    return std::vector<std::pair<int, int>>{{30, 30}, {30 + offset, 30 + offset}};
  };
  RotorDetectorConfig config;
  config.sensor = sensor;
  RotorDetector detector(config);
  std::size_t windows_touching = 0;
  std::size_t windows_with_two = 0;
  detector.push(spinning_discs(sensor, centres, 1200000),
                [&](std::int64_t t_end_us, std::span<const Detection> d, std::size_t) {
                  if (t_end_us <= 940000) return;  // the second has not arrived yet
                  ++windows_touching;
                  windows_with_two += d.size() == 2;
                });
  EXPECT_GT(windows_touching, 10u);
  EXPECT_EQ(windows_with_two, windows_touching);
}

TEST(RotorDetector, RefusesSettingsOutOfRange) {
  const auto refused = [](auto change) {
    RotorDetectorConfig config;
    config.sensor = {640, 480};
    change(config);
    EXPECT_THROW(RotorDetector{config}, ConfigError);
  };
  refused([](RotorDetectorConfig& c) { c.sensor = {}; });
  refused([](RotorDetectorConfig& c) { c.window_us = 0; });
  refused([](RotorDetectorConfig& c) { c.max_blade_pass_hz = c.min_blade_pass_hz; });
  refused([](RotorDetectorConfig& c) { c.period_tolerance = 1.5; });
  refused([](RotorDetectorConfig& c) { c.cell_px = 0; });
  refused([](RotorDetectorConfig& c) { c.min_score = 2.0; });  // no box could pass
  refused([](RotorDetectorConfig& c) { c.keep_hidden_us = -1; });
}

}  // namespace
}  // namespace evmocap::detect
