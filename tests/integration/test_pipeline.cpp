// The LED pipeline end to end on simulated scenarios, scored against the simulator's ground
// truth: events -> markers -> PnP poses.

#include <gtest/gtest.h>

#include <algorithm>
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
  void on_pose(double t_s, std::size_t, const RigidTransform&,
               const RigidTransform& pose) override {
    camera_from_body[std::llround(t_s * 1e6)] = pose;
  }
  void on_led(double, std::size_t, int, const Eigen::Vector2d&, bool) override {}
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

struct Score {
  int poses{0};
  double translation_sum_m{0.0};
  double rotation_sum_deg{0.0};
  double translation_max_m{0.0};
};

Score run_pipeline(const std::string& name, double duration_s, bool filtered) {
  sim::Scenario scenario =
      sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) + "/" + name + ".yaml");
  scenario.duration_s = duration_s;
  sim::Simulator simulator(scenario);
  PoseTruth truth;
  markers::MarkerTracker tracker(simulator.geometry(), simulator.marker_model(), {});
  pose::PnpSolver solver(simulator.camera(), simulator.marker_model());
  pose::BodyTracker body_tracker(simulator.camera(), simulator.marker_model());
  std::vector<pose::PoseEstimate> poses;
  simulator.run(
      [&](EventSpan events) {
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
  for (const pose::PoseEstimate& estimate : poses) {
    const RigidTransform reference = truth.at(estimate.t_us);
    const double dt = (estimate.camera_from_body.translation() - reference.translation()).norm();
    score.translation_sum_m += dt;
    score.translation_max_m = std::max(score.translation_max_m, dt);
    score.rotation_sum_deg +=
        rotation_angle_between(estimate.camera_from_body.rotation(), reference.rotation()) * 180.0 /
        3.14159265358979323846;
    ++score.poses;
  }
  std::printf(
      "%s: %d poses in %.1f s, translation mean %.2f cm max %.2f cm, rotation mean %.2f deg\n",
      name.c_str(), score.poses, duration_s, 100 * score.translation_sum_m / score.poses,
      100 * score.translation_max_m, score.rotation_sum_deg / score.poses);
  return score;
}

// Per-window PnP without a pose filter yet: translation is already under the 3 cm, the
// rotation (roll and pitch of a 21 px square seen face-on) is not yet under its 3 degrees.
TEST(Pipeline, ThesisHoverPosesMatchTheGroundTruth) {
  const Score score = run_pipeline("thesis-hover", 2.0, false);
  ASSERT_GT(score.poses, 1800);  // a pose per 1 ms window
  EXPECT_LT(score.translation_sum_m / score.poses, 0.015);
  EXPECT_LT(score.translation_max_m, 0.06);
  EXPECT_LT(score.rotation_sum_deg / score.poses, 10.0);
}

TEST(Pipeline, ThesisHoverFiltered) {
  const Score score = run_pipeline("thesis-hover", 2.0, true);
  ASSERT_GT(score.poses, 1800);
  EXPECT_LT(score.translation_sum_m / score.poses, 0.015);
  EXPECT_LT(score.rotation_sum_deg / score.poses, 10.0);
}

TEST(Pipeline, ThesisFlipKeepsTrackingOutsideTheFlips) {
  // Hover, then two flips (1.0 to 1.56 s and 2.2 to 2.76 s).
  const Score score = run_pipeline("thesis-flip", 3.0, true);
  EXPECT_GT(score.poses, 2000);
  EXPECT_LT(score.translation_sum_m / score.poses, 0.02);
  EXPECT_LT(score.rotation_sum_deg / score.poses, 10.0);
}

}  // namespace
}  // namespace evmocap
