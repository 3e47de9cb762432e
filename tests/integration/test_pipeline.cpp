// The LED pipeline end to end on simulated scenarios, scored against the simulator's ground
// truth: events -> markers -> PnP poses.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <evmocap/markers/marker_tracker.hpp>
#include <evmocap/pose/body_tracker.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <map>
#include <string>

namespace evmocap {
namespace {

struct PoseTruth final : sim::GroundTruthSink {
  std::map<std::int64_t, RigidTransform> camera_from_body;  // by microsecond
  std::map<std::int64_t, int> visible_leds;                 // by microsecond
  // The first body's truth (the body run_pipeline tracks).
  void on_pose(double t_s, std::size_t body, const RigidTransform&,
               const RigidTransform& pose) override {
    if (body == 0) camera_from_body[std::llround(t_s * 1e6)] = pose;
  }
  void on_led(double t_s, std::size_t body, int, const Eigen::Vector2d&, bool visible) override {
    if (body == 0) visible_leds[std::llround(t_s * 1e6)] += visible ? 1 : 0;
  }
  void on_box(double, std::size_t, const sim::BoxTruth&) override {}
  [[nodiscard]] RigidTransform at(std::int64_t t_us) const {
    auto after = camera_from_body.lower_bound(t_us);
    if (after == camera_from_body.end()) return std::prev(after)->second;
    if (after == camera_from_body.begin() || after->first == t_us) return after->second;
    const auto before = std::prev(after);
    const double f = static_cast<double>(t_us - before->first) /
                     static_cast<double>(after->first - before->first);
    return RigidTransform::interpolate(before->second, after->second, f);
  }
};

/// Roll, pitch and yaw (ZYX) of a rotation, degrees.
Eigen::Vector3d rpy_deg(const Eigen::Matrix3d& r) {
  const double d = 180.0 / 3.14159265358979323846;
  return {std::atan2(r(2, 1), r(2, 2)) * d, -std::asin(std::clamp(r(2, 0), -1.0, 1.0)) * d,
          std::atan2(r(1, 0), r(0, 0)) * d};
}

double wrap_deg(double a) {
  return std::remainder(a, 360.0);
}

struct Score {
  int poses{0};
  Eigen::Vector3d rpy_error_sum_deg{Eigen::Vector3d::Zero()};
  std::vector<double> reacquisition_ms;  // per return of three visible LEDs
  double translation_sum_m{0.0};
  double rotation_sum_deg{0.0};
  double translation_max_m{0.0};
};

/// `tick_us` > 0: every event's time rounded down to a multiple of it, as a generator that
/// renders frames stamps them.
Score run_pipeline(const std::string& name, double duration_s, bool filtered,
                   std::int64_t tick_us = 0) {
  sim::Scenario scenario =
      sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) + "/" + name + ".yaml");
  scenario.duration_s = duration_s;
  sim::Simulator simulator(scenario);
  PoseTruth truth;
  markers::MarkerTracker tracker(simulator.geometry(), simulator.marker_model(), {});
  pose::PnpSolver solver(simulator.camera(), simulator.marker_model());
  pose::BodyTracker body_tracker(simulator.camera(), simulator.marker_model());
  std::vector<pose::PoseEstimate> poses;
  std::vector<Event> ticked;
  simulator.run(
      [&](EventSpan events) {
        if (tick_us > 0) {
          ticked.assign(events.begin(), events.end());
          for (Event& e : ticked) e.t_us = e.t_us / tick_us * tick_us;
          events = ticked;
        }
        tracker.add(events, [&](std::span<const MarkerObservation> observations) {
          const auto estimate =
              filtered ? body_tracker.update(0, observations) : solver.solve(0, observations);
          if (estimate) poses.push_back(*estimate);
        });
      },
      &truth);
  Score score;
  std::vector<double> rotation_errors;
  for (const pose::PoseEstimate& estimate : poses)
    rotation_errors.push_back(rotation_angle_between(estimate.camera_from_body.rotation(),
                                                     truth.at(estimate.t_us).rotation()) *
                              180.0 / 3.14159265358979323846);
  std::sort(rotation_errors.begin(), rotation_errors.end());
  if (!rotation_errors.empty())
    std::printf("rotation error p50 %.2f p90 %.2f p99 %.2f max %.2f deg\n",
                rotation_errors[rotation_errors.size() / 2],
                rotation_errors[rotation_errors.size() * 9 / 10],
                rotation_errors[rotation_errors.size() * 99 / 100], rotation_errors.back());
  // Reacquisition: from each time three LEDs become visible again to the next pose.
  bool was_visible = true;
  std::size_t next_pose = 0;
  for (const auto& [t_us, count] : truth.visible_leds) {
    const bool visible = count >= 3;
    if (visible && !was_visible) {
      while (next_pose < poses.size() && poses[next_pose].t_us < t_us) ++next_pose;
      if (next_pose < poses.size())
        score.reacquisition_ms.push_back(static_cast<double>(poses[next_pose].t_us - t_us) * 1e-3);
    }
    was_visible = visible;
  }
  for (const double ms : score.reacquisition_ms) std::printf("  reacquired after %.2f ms\n", ms);
  for (const pose::PoseEstimate& estimate : poses) {
    const RigidTransform reference = truth.at(estimate.t_us);
    // Roll, pitch and yaw of the body in a level frame (camera axes turned to the body's
    // nominal attitude: the camera looks up at the body's underside).
    const Eigen::Matrix3d level =
        Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Vector3d e = rpy_deg(level * estimate.camera_from_body.rotation_matrix());
    const Eigen::Vector3d g = rpy_deg(level * reference.rotation_matrix());
    for (int k = 0; k < 3; ++k) score.rpy_error_sum_deg[k] += std::abs(wrap_deg(e[k] - g[k]));
    const double dt = (estimate.camera_from_body.translation() - reference.translation()).norm();
    score.translation_sum_m += dt;
    score.translation_max_m = std::max(score.translation_max_m, dt);
    score.rotation_sum_deg +=
        rotation_angle_between(estimate.camera_from_body.rotation(), reference.rotation()) * 180.0 /
        3.14159265358979323846;
    ++score.poses;
  }
  const Eigen::Vector3d rpy = score.rpy_error_sum_deg / std::max(score.poses, 1);
  std::printf(
      "%s%s: %d poses in %.1f s, translation mean %.2f cm max %.2f cm, rotation mean %.2f deg "
      "(roll %.2f, pitch %.2f, yaw %.2f)\n",
      name.c_str(), filtered ? " (filtered)" : "", score.poses, duration_s,
      100 * score.translation_sum_m / score.poses, 100 * score.translation_max_m,
      score.rotation_sum_deg / score.poses, rpy.x(), rpy.y(), rpy.z());
  return score;
}

// Per-window PnP without a pose filter yet: translation is already under the 3 cm, the
// rotation (roll and pitch of a 21 px square seen face-on) is not yet under its 3 degrees.
TEST(Pipeline, ThesisHoverPosesMatchTheGroundTruth) {
  const Score score = run_pipeline("thesis-hover", 1.0, false);
  ASSERT_GT(score.poses, 900);  // a pose per 1 ms window
  EXPECT_LT(score.translation_sum_m / score.poses, 0.015);
  EXPECT_LT(score.translation_max_m, 0.06);
  EXPECT_LT(score.rotation_sum_deg / score.poses, 10.0);
}

TEST(Pipeline, ThesisHoverFiltered) {
  const Score score = run_pipeline("thesis-hover", 1.0, true);
  ASSERT_GT(score.poses, 900);
  EXPECT_LT(score.translation_sum_m / score.poses, 0.015);
  EXPECT_LT(score.rotation_sum_deg / score.poses, 10.0);
}

// A generator that renders 10,000 frames a second and stamps each event with its frame's time:
// the 1610 Hz LED's intervals read 600 or 700 us against a period of 621 +- 12 us. The tracker
// finds the 100 us tick and widens the tolerances.
TEST(Pipeline, ThesisHoverWithTimesOfAFrameTick) {
  const Score score = run_pipeline("thesis-hover", 1.0, true, 100);
  ASSERT_GT(score.poses, 900);
  EXPECT_LT(score.translation_sum_m / score.poses, 0.015);
  EXPECT_LT(score.rotation_sum_deg / score.poses, 10.0);
}

// The thesis-flip targets: translation <= 3 cm mean, roll and pitch <= 3 degrees, yaw
// <= 1 degree, and tracking regained within 5 ms of three LEDs being visible again.
TEST(Pipeline, ThesisFlipMeetsTheAccuracyAndReacquisitionTargets) {
  // Hover, then two flips (1.0 to 1.56 s and 2.2 to 2.76 s).
  const Score score = run_pipeline("thesis-flip", 3.0, true);
  EXPECT_GT(score.poses, 2000);
  EXPECT_LT(score.translation_sum_m / score.poses, 0.03);
  const Eigen::Vector3d rpy = score.rpy_error_sum_deg / score.poses;
  EXPECT_LT(rpy.x(), 3.0);
  EXPECT_LT(rpy.y(), 3.0);
  EXPECT_LT(rpy.z(), 1.0);
  ASSERT_EQ(score.reacquisition_ms.size(), 2u);
  for (const double ms : score.reacquisition_ms) EXPECT_LE(ms, 5.0);
}

// Robustness: the flip in a hostile room (mains flicker at 100 Hz on every lit pixel, 300 hot
// pixels, ten times the background noise) still meets the flip's targets.
TEST(Pipeline, ThesisFlipUnderFlickerHotPixelsAndNoise) {
  const Score score = run_pipeline("thesis-hostile", 3.0, true);
  EXPECT_GT(score.poses, 2000);
  EXPECT_LT(score.translation_sum_m / score.poses, 0.03);
  const Eigen::Vector3d rpy = score.rpy_error_sum_deg / score.poses;
  EXPECT_LT(rpy.x(), 3.0);
  EXPECT_LT(rpy.y(), 3.0);
  EXPECT_LT(rpy.z(), 1.0);
  ASSERT_EQ(score.reacquisition_ms.size(), 2u);
  for (const double ms : score.reacquisition_ms) EXPECT_LE(ms, 5.0);
}

// Robustness: the camera mount shakes (arena-shaky); the first drone keeps within the VGA bars.
TEST(Pipeline, ShakenCameraStillTracks) {
  const Score score = run_pipeline("arena-shaky", 0.6, true);
  EXPECT_GT(score.poses, 550);
  EXPECT_LT(score.translation_sum_m / score.poses, 0.01);
  EXPECT_LT(score.rotation_sum_deg / score.poses, 3.0);
}

// Rigs unlike the thesis' (the bar for unseen streams: <= 1 cm, <= 3 degrees at
// 346x260 and 640x480): five LEDs not in one plane, kilohertz frequencies far above or below
// the thesis' set, a lens with distortion, a figure-8 at 1.3 m.
TEST(Pipeline, DavisRigWithFiveNonCoplanarKilohertzLeds) {
  const Score score = run_pipeline("davis-rig", 1.5, true);
  EXPECT_GT(score.poses, 1400);
  EXPECT_LT(score.translation_sum_m / score.poses, 0.01);
  EXPECT_LT(score.rotation_sum_deg / score.poses, 3.0);
}

TEST(Pipeline, VgaRigAtOnePointThreeMetresWithSlowLeds) {
  // Also the VGA bar: translation <= 1 cm at 1-1.5 m.
  const Score score = run_pipeline("vga-rig", 1.0, true);
  EXPECT_GT(score.poses, 900);
  EXPECT_LT(score.translation_sum_m / score.poses, 0.01);
  EXPECT_LT(score.rotation_sum_deg / score.poses, 3.0);
}

}  // namespace
}  // namespace evmocap

namespace evmocap {
namespace {

struct BodyTruths final : sim::GroundTruthSink {
  std::vector<std::map<std::int64_t, RigidTransform>> camera_from_body;  // per body, by us
  void on_pose(double t_s, std::size_t body, const RigidTransform&,
               const RigidTransform& pose) override {
    if (body >= camera_from_body.size()) camera_from_body.resize(body + 1);
    camera_from_body[body][std::llround(t_s * 1e6)] = pose;
  }
  void on_led(double, std::size_t, int, const Eigen::Vector2d&, bool) override {}
  void on_box(double, std::size_t, const sim::BoxTruth&) override {}
  [[nodiscard]] const RigidTransform& nearest(std::size_t body, std::int64_t t_us) const {
    const auto& poses = camera_from_body.at(body);
    auto after = poses.lower_bound(t_us);
    if (after == poses.end()) return std::prev(after)->second;
    if (after == poses.begin()) return after->second;
    const auto before = std::prev(after);
    return t_us - before->first < after->first - t_us ? before->second : after->second;
  }
};

// Several drones under a VGA ceiling camera (the paper's rig): every drone keeps its own identity
// (no pose of one lies nearer another drone's truth) and each is within a centimetre and a few
// degrees once its start has settled.
void expect_drones_keep_their_identities(const std::string& scenario_file, double duration_s,
                                         std::size_t drones, double min_pose_fraction = 0.9) {
  sim::Scenario scenario =
      sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) + "/" + scenario_file);
  scenario.duration_s = duration_s;
  sim::Simulator simulator(scenario);
  const MarkerModel model = simulator.marker_model();
  ASSERT_EQ(model.bodies.size(), drones);
  BodyTruths truth;
  markers::MarkerTracker tracker(simulator.geometry(), model, {});
  pose::BodyTracker bodies(simulator.camera(), model);
  std::vector<pose::PoseEstimate> poses;
  simulator.run(
      [&](EventSpan events) {
        tracker.add(events, [&](std::span<const MarkerObservation> observations) {
          for (std::size_t b = 0; b < model.bodies.size(); ++b)
            if (const auto estimate = bodies.update(b, observations)) poses.push_back(*estimate);
        });
      },
      &truth);
  constexpr std::int64_t kSettled_us = 300000;  // a start may race its mirror for a few 100 ms
  std::vector<int> counted(drones, 0);
  std::vector<int> swaps(drones, 0);
  std::vector<double> translation_sum_m(drones, 0.0);
  std::vector<double> rotation_sum_deg(drones, 0.0);
  for (const pose::PoseEstimate& estimate : poses) {
    const std::size_t b = estimate.body;
    const Eigen::Vector3d p = estimate.camera_from_body.translation();
    const double own_m = (p - truth.nearest(b, estimate.t_us).translation()).norm();
    for (std::size_t other = 0; other < model.bodies.size(); ++other)
      if (other != b && (p - truth.nearest(other, estimate.t_us).translation()).norm() < own_m)
        ++swaps[b];
    if (estimate.t_us < kSettled_us) continue;
    ++counted[b];
    translation_sum_m[b] += own_m;
    rotation_sum_deg[b] += rotation_angle_between(estimate.camera_from_body.rotation(),
                                                  truth.nearest(b, estimate.t_us).rotation()) *
                           180.0 / 3.14159265358979323846;
  }
  // At 1 kHz, less a part for LEDs that leave the view or hide behind a rotor.
  const int min_poses =
      static_cast<int>(min_pose_fraction * (duration_s - kSettled_us * 1e-6) * 1000.0);
  for (std::size_t b = 0; b < drones; ++b) {
    const double translation_cm = 100.0 * translation_sum_m[b] / std::max(counted[b], 1);
    const double rotation_deg = rotation_sum_deg[b] / std::max(counted[b], 1);
    std::printf(
        "%s: %d poses after 0.3 s, translation mean %.2f cm, rotation mean %.2f deg, "
        "%d identity swaps\n",
        model.bodies[b].name.c_str(), counted[b], translation_cm, rotation_deg, swaps[b]);
    EXPECT_EQ(swaps[b], 0) << model.bodies[b].name;
    EXPECT_GT(counted[b], min_poses) << model.bodies[b].name;
    EXPECT_LT(translation_cm, 1.0) << model.bodies[b].name;
    EXPECT_LT(rotation_deg, 3.0) << model.bodies[b].name;
  }
}

// Four drones, each with its own four LED frequencies.
TEST(Pipeline, FourDronesAtVgaKeepTheirIdentities) {
  expect_drones_keep_their_identities("arena-4.yaml", 1.2, 4);
}

// Six drones with 24 LED frequencies 100 Hz apart: an LED that leaves the view (two of
// tello5's at 1.5 s) must not take a neighbouring frequency's blob.
TEST(Pipeline, TwentyFourFrequenciesKeepEachDronesLedsApart) {
  expect_drones_keep_their_identities("arena-6.yaml", 2.0, 6, 0.7);
}

// Six drones whose 24 LEDs share one carrier and differ only by their blink codes.
TEST(Pipeline, SixDronesNamedByBlinkCodesKeepTheirIdentities) {
  expect_drones_keep_their_identities("arena-6-coded.yaml", 1.0, 6);
}

struct SlowRigRun {
  std::size_t held_poses, plain_poses;  // with LEDs held, and without (hold_periods = 0)
  double translation_m, rotation_deg;   // mean, held
};

/// vga-rig for 1 s with its five LEDs at these frequencies.
SlowRigRun slow_vga_rig(const std::array<double, 5>& frequencies_hz) {
  sim::Scenario scenario = sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) + "/vga-rig.yaml");
  scenario.duration_s = 1.0;
  EXPECT_EQ(scenario.bodies.at(0).leds.size(), frequencies_hz.size());
  for (std::size_t i = 0; i < frequencies_hz.size(); ++i)
    scenario.bodies[0].leds.at(i).frequency_hz = frequencies_hz[i];
  sim::Simulator simulator(scenario);
  PoseTruth truth;
  markers::MarkerTracker::Config not_held;
  not_held.tracker.hold_periods = 0.0;
  markers::MarkerTracker held_tracker(simulator.geometry(), simulator.marker_model(), {});
  markers::MarkerTracker plain_tracker(simulator.geometry(), simulator.marker_model(), not_held);
  pose::BodyTracker held_bodies(simulator.camera(), simulator.marker_model());
  pose::BodyTracker plain_bodies(simulator.camera(), simulator.marker_model());
  std::vector<pose::PoseEstimate> held, plain;
  simulator.run(
      [&](EventSpan events) {
        held_tracker.add(events, [&](std::span<const MarkerObservation> observations) {
          if (const auto estimate = held_bodies.update(0, observations)) held.push_back(*estimate);
        });
        plain_tracker.add(events, [&](std::span<const MarkerObservation> observations) {
          if (const auto estimate = plain_bodies.update(0, observations))
            plain.push_back(*estimate);
        });
      },
      &truth);
  double translation_m = 0.0, rotation_deg = 0.0;
  for (const pose::PoseEstimate& estimate : held) {
    const RigidTransform reference = truth.at(estimate.t_us);
    translation_m += (estimate.camera_from_body.translation() - reference.translation()).norm();
    rotation_deg +=
        rotation_angle_between(estimate.camera_from_body.rotation(), reference.rotation()) * 180.0 /
        3.14159265358979323846;
  }
  const auto n = static_cast<double>(std::max<std::size_t>(held.size(), 1));
  std::printf("vga-rig at %.0f-%.0f Hz: %zu poses held, %zu not; held: %.2f cm, %.2f deg mean\n",
              frequencies_hz.front(), frequencies_hz.back(), held.size(), plain.size(),
              100.0 * translation_m / n, rotation_deg / n);
  return {held.size(), plain.size(), translation_m / n, rotation_deg / n};
}

TEST(Pipeline, VgaRigWithLedsBelowFiveHundredHertzKeepsTheKilohertzRate) {
  // vga-rig's LEDs at 210-450 Hz: each blinks less than twice per 1 ms window, so in many
  // windows fewer than three are seen. Holding each LED for one of its periods (fused at its
  // age) keeps a pose in nearly every window; without, one in five is missing.
  const SlowRigRun run = slow_vga_rig({210.0, 270.0, 330.0, 390.0, 450.0});
  EXPECT_GT(run.held_poses, 950u);
  EXPECT_LT(run.plain_poses, 850u);
  EXPECT_LT(run.translation_m, 0.005);
  EXPECT_LT(run.rotation_deg, 1.0);
}

TEST(Pipeline, VgaRigWithLedsAtOneHundredToOneHundredEightyHertzKeepsItsPose) {
  // Each LED is measured in a third to a half of the windows and four are rarely in one: the
  // body starts from the LEDs held in the last few milliseconds, and each held LED is fused
  // once (263 poses in this second, 0.95 cm and 1.52 degrees, when they were fused in every
  // window they were reported in and a start needed four in one window).
  const SlowRigRun run = slow_vga_rig({100.0, 120.0, 140.0, 160.0, 180.0});
  EXPECT_GT(run.held_poses, 850u);
  EXPECT_LT(run.translation_m, 0.008);
  EXPECT_LT(run.rotation_deg, 1.2);
}

}  // namespace
}  // namespace evmocap
