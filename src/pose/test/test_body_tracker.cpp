#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/pose/body_tracker.hpp>
#include <evmocap/pose/intrinsics.hpp>
#include <limits>
#include <optional>
#include <random>

namespace evmocap::pose {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

CameraModel vga() {
  CameraModel::Config c;
  c.width_px = 640;
  c.height_px = 480;
  c.fx_px = 533.3;
  c.fy_px = 533.3;
  c.cx_px = 319.5;
  c.cy_px = 239.5;
  c.distortion = DistortionModel::kPlumbBob;
  c.coefficients = {-0.05, 0.01, 0.0, 0.0, 0.0};
  return CameraModel(c);
}

/// A Tello-sized drone: four LEDs on a 7 cm square, seen from a ceiling camera 2 m above it,
/// where a pose and its mirror about the line of sight fit one image almost equally well.
MarkerModel small_square() {
  MarkerModel model;
  model.bodies.push_back({"tello",
                          {{0, 700.0, {0.035, 0.035, 0.016}},
                           {1, 800.0, {-0.035, 0.035, 0.016}},
                           {2, 900.0, {-0.035, -0.035, 0.016}},
                           {3, 1000.0, {0.035, -0.035, 0.016}}}});
  return model;
}

/// The camera looks down; the body flies level at 2 m depth, off the optical axis, tilting
/// slowly (as a drone accelerating along its path).
RigidTransform flight(double t_s, double x0_m, double y0_m, double phase) {
  const double tilt = 8.0 * kDegree * std::sin(2.0 * t_s + phase);
  const Eigen::Quaterniond level(
      Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond q =
      level * Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(phase), std::sin(phase), 0.0));
  return RigidTransform(q, Eigen::Vector3d(x0_m + 0.2 * t_s, y0_m, 2.0));
}

struct TrackedRun {
  double late_mean_rotation_error_deg;
  std::size_t poses;
};

/// burst_px: from 0.35 s, every 0.1 s, 6 updates whose LEDs are each displaced this far in a
/// random direction (a strobe's delayed read-out).
TrackedRun track(const BodyTrackerConfig& config, double x0_m, double y0_m, double phase,
                 std::uint64_t seed, double burst_px = 0.0) {
  const CameraModel camera = vga();
  const MarkerModel model = small_square();
  BodyTracker tracker(camera, model, config);
  std::mt19937_64 random(seed);
  std::normal_distribution<double> noise(0.0, 0.15);
  std::uniform_real_distribution<double> direction(0.0, 2.0 * 3.14159265358979323846);
  double late_error = 0.0;
  std::size_t late = 0;
  std::size_t poses = 0;
  for (int k = 0; k < 600; ++k) {  // 0.6 s at 1 kHz
    const double t_s = 0.001 * k;
    const RigidTransform truth = flight(t_s, x0_m, y0_m, phase);
    std::vector<MarkerObservation> observations;
    const bool burst = k >= 350 && (k - 350) % 100 < 6;
    for (const MarkerLed& led : model.bodies[0].leds) {
      const auto pixel = camera.project(truth * led.position_m);
      EXPECT_TRUE(pixel);
      const double angle = direction(random);
      const double shift_px = burst ? burst_px : 0.0;
      observations.push_back({static_cast<std::int64_t>(std::llround(t_s * 1e6)), 0, led.id,
                              pixel->x() + noise(random) + shift_px * std::cos(angle),
                              pixel->y() + noise(random) + shift_px * std::sin(angle), 1.0});
    }
    const auto estimate = tracker.update(0, observations);
    if (!estimate) continue;
    ++poses;
    EXPECT_GE(estimate->hypotheses, 1);
    if (k >= 300) {
      late_error +=
          rotation_angle_between(estimate->camera_from_body.rotation(), truth.rotation()) / kDegree;
      ++late;
    }
  }
  return {late > 0 ? late_error / static_cast<double>(late) : 180.0, poses};
}

TEST(BodyTracker, AFarSmallSquareEndsOnItsTruePoseNotItsMirror) {
  // Ten starts around the field of view, 0.4-0.5 m off the optical axis at 2 m (lines of sight
  // 11-14 degrees off it, so the mirror lies some 20-30 degrees away), with 0.15 px of noise;
  // each one's two PnP solutions race, and the true pose must win on every one of them. (Nearer the
  // axis the mirror is close to the true pose, and a level drone's tilt is only seen through
  // foreshortening: at 2 m a 7 cm square tilted by 10 degrees changes its image by 0.14 px.)
  int mirrors_without_race = 0;
  std::vector<double> errors_deg;
  BodyTrackerConfig no_race;
  no_race.max_hypotheses = 1;
  for (int i = 0; i < 10; ++i) {
    const double radius_m = 0.4 + 0.05 * (i % 3);
    const double x0 = radius_m * std::cos(0.63 * i) - 0.06;  // the body moves 12 cm along x
    const double y0 = radius_m * std::sin(0.63 * i);
    const double phase = 0.7 * i;
    const TrackedRun raced = track({}, x0, y0, phase, 100 + static_cast<std::uint64_t>(i));
    EXPECT_EQ(raced.poses, 600u) << "start " << i;
    EXPECT_LT(raced.late_mean_rotation_error_deg, 8.0) << "start " << i << " ended on the mirror";
    errors_deg.push_back(raced.late_mean_rotation_error_deg);
    if (track(no_race, x0, y0, phase, 100 + static_cast<std::uint64_t>(i))
            .late_mean_rotation_error_deg > 10.0)
      ++mirrors_without_race;
  }
  std::nth_element(errors_deg.begin(), errors_deg.begin() + 5, errors_deg.end());
  EXPECT_LT(errors_deg[5], 2.0);
  // The test has teeth: choosing from the first image alone ends on the mirror for some starts.
  EXPECT_GE(mirrors_without_race, 1);
}

/// The thesis' set-up: a DVS128 (f = 112.5 px) 1.05 m below a 20 cm square of LEDs, near the
/// optical axis, hovering with a slow sway; 0.25 px of noise on the LEDs.
struct HoverRun {
  double mean_rotation_error_deg;
  std::size_t poses;
  std::size_t racing;  // poses reported while another hypothesis raced
};
HoverRun hover(const BodyTrackerConfig& config, std::uint64_t seed) {
  CameraModel::Config c;
  c.width_px = 128;
  c.height_px = 128;
  c.fx_px = 112.5;
  c.fy_px = 112.5;
  c.cx_px = 63.5;
  c.cy_px = 63.5;
  const CameraModel camera(c);
  MarkerModel model;
  model.bodies.push_back({"ardrone",
                          {{0, 740.0, {0.1, 0.1, -0.02}},
                           {1, 1030.0, {-0.1, 0.1, -0.02}},
                           {2, 1320.0, {-0.1, -0.1, -0.02}},
                           {3, 1610.0, {0.1, -0.1, -0.02}}}});
  BodyTracker tracker(camera, model, config);
  std::mt19937_64 random(seed);
  std::normal_distribution<double> noise(0.0, 0.25);
  HoverRun run{0.0, 0, 0};
  for (int k = 0; k < 1000; ++k) {  // 1 s at 1 kHz
    const double t_s = 0.001 * k;
    const double sway = 5.0 * kDegree * std::sin(3.0 * t_s);
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX())) *
        Eigen::AngleAxisd(sway, Eigen::Vector3d::UnitY());
    const RigidTransform truth(q, Eigen::Vector3d(0.02 + 0.02 * std::sin(2.0 * t_s), 0.02, 1.05));
    std::vector<MarkerObservation> observations;
    for (const MarkerLed& led : model.bodies[0].leds) {
      const auto pixel = camera.project(truth * led.position_m);
      EXPECT_TRUE(pixel);
      observations.push_back({static_cast<std::int64_t>(std::llround(t_s * 1e6)), 0, led.id,
                              pixel->x() + noise(random), pixel->y() + noise(random), 1.0});
    }
    const auto estimate = tracker.update(0, observations);
    if (!estimate) continue;
    ++run.poses;
    run.racing += estimate->hypotheses > 1 ? 1u : 0u;
    run.mean_rotation_error_deg +=
        rotation_angle_between(estimate->camera_from_body.rotation(), truth.rotation()) / kDegree;
  }
  if (run.poses > 0) run.mean_rotation_error_deg /= static_cast<double>(run.poses);
  return run;
}

TEST(BodyTracker, ChallengersThatMergeWithTheTrackedPoseComeLessOften) {
  // A PnP solution from four LEDs 20 px apart is several degrees off, so a challenge every
  // 20 ms mostly races the tracked pose against itself until the two merge; after each merge
  // that leaves nothing else racing, the next challenge waits twice as long. The poses are the
  // same.
  BodyTrackerConfig no_back_off;
  no_back_off.max_challenge_interval_s = no_back_off.challenge_interval_s;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const HoverRun run = hover({}, seed);
    const HoverRun without = hover(no_back_off, seed);
    std::printf(
        "seed %lu: %zu of %zu poses with a race (%zu of %zu without the back-off), "
        "rotation error %.2f deg (%.2f)\n",
        static_cast<unsigned long>(seed), run.racing, run.poses, without.racing, without.poses,
        run.mean_rotation_error_deg, without.mean_rotation_error_deg);
    EXPECT_EQ(run.poses, 1000u);
    EXPECT_LT(3 * run.racing, 2 * without.racing) << "seed " << seed;
    EXPECT_LT(run.mean_rotation_error_deg, without.mean_rotation_error_deg + 0.3)
        << "seed " << seed;
  }
}

TEST(BodyTracker, BurstsOfDisplacedLedsDoNotOverturnTheRace) {
  // The starts of the test above, with a burst of LEDs displaced by 3, 4 or 5 px every 0.1 s.
  int overturned_without_cap = 0;
  BodyTrackerConfig uncapped;
  uncapped.max_evidence_per_update = std::numeric_limits<double>::infinity();
  // Nor are outvoted LEDs left out, which also keeps some bursts from the race.
  uncapped.filter.outvoted_max_miss_sigmas = std::numeric_limits<double>::infinity();
  for (const double burst_px : {3.0, 4.0, 5.0})
    for (int i = 0; i < 10; ++i) {
      const double radius_m = 0.4 + 0.05 * (i % 3);
      const double x0 = radius_m * std::cos(0.63 * i) - 0.06;
      const double y0 = radius_m * std::sin(0.63 * i);
      const double phase = 0.7 * i;
      const auto seed = 100 + static_cast<std::uint64_t>(i);
      const double capped_deg =
          track({}, x0, y0, phase, seed, burst_px).late_mean_rotation_error_deg;
      const double uncapped_deg =
          track(uncapped, x0, y0, phase, seed, burst_px).late_mean_rotation_error_deg;
      EXPECT_LT(capped_deg, 8.0) << "start " << i << ", bursts of " << burst_px << " px";
      std::printf(
          "bursts of %.0f px, start %d: late mean rotation error %.2f deg (%.2f without "
          "the cap)\n",
          burst_px, i, capped_deg, uncapped_deg);
      if (uncapped_deg > 8.0) ++overturned_without_cap;
    }
  // The test has teeth: without the cap, bursts overturn the race on some starts.
  EXPECT_GE(overturned_without_cap, 2);
}

TEST(BodyTracker, ReportsQualityAndCovariance) {
  const CameraModel camera = vga();
  const MarkerModel model = small_square();
  BodyTracker tracker(camera, model);
  std::optional<PoseEstimate> last;
  for (int k = 0; k < 200; ++k) {
    const double t_s = 0.001 * k;
    std::vector<MarkerObservation> observations;
    const RigidTransform truth = flight(t_s, 0.3, 0.2, 0.4);
    for (const MarkerLed& led : model.bodies[0].leds) {
      const auto pixel = camera.project(truth * led.position_m);
      observations.push_back({k * 1000, 0, led.id, pixel->x(), pixel->y(), 1.0});
    }
    last = tracker.update(0, observations);
    ASSERT_TRUE(last);
  }
  EXPECT_EQ(last->markers_used, 4);
  EXPECT_LT(last->reprojection_rms_px, 0.2);
  // The covariance is symmetric positive definite and shrinks as LEDs keep arriving.
  const Eigen::Matrix<double, 6, 6> c = last->covariance;
  EXPECT_LT((c - c.transpose()).norm(), 1e-12);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eigen(c);
  EXPECT_GT(eigen.eigenvalues().minCoeff(), 0.0);
  // Depth is what a small, far layout shows least: its sigma exceeds the lateral ones, and
  // all are millimetres.
  const Eigen::Vector3d sigma_m = c.diagonal().head<3>().cwiseSqrt();
  EXPECT_GT(sigma_m.z(), 2.0 * std::max(sigma_m.x(), sigma_m.y())) << sigma_m.transpose();
  EXPECT_LT(sigma_m.maxCoeff(), 0.02) << sigma_m.transpose();
  EXPECT_LT(sigma_m.x(), 0.005) << sigma_m.transpose();
}

TEST(BodyTracker, AThreeLedLayoutStartsAndKeepsAPose) {
  // Three LEDs on a 30 cm triangle at about 1 m, turning: SQPnP starts it (four LEDs were
  // needed before), and the tracker reports a pose at every update.
  CameraModel::Config c;
  c.width_px = 346;
  c.height_px = 260;
  c.fx_px = c.fy_px = 260.0;
  c.cx_px = 172.5;
  c.cy_px = 129.5;
  const CameraModel camera(c);
  MarkerModel model;
  model.bodies.push_back({"tri",
                          {{0, 700.0, {0.15, 0.0, 0.0}},
                           {1, 900.0, {-0.1, 0.12, 0.0}},
                           {2, 1100.0, {-0.08, -0.13, 0.03}}}});
  BodyTracker tracker(camera, model);
  std::mt19937_64 random(3);
  std::normal_distribution<double> noise(0.0, 0.1);
  int poses = 0;
  double late_translation_m = 0.0;
  int late = 0;
  for (int k = 0; k < 500; ++k) {
    const double t = 0.001 * k;
    const Eigen::Quaterniond q =
        Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(0.4 * std::sin(4.0 * t), Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(0.3 * t, Eigen::Vector3d::UnitZ());
    const RigidTransform truth(q, Eigen::Vector3d(0.1 * std::sin(2.0 * t), 0.05, 1.0));
    std::vector<MarkerObservation> observations;
    for (const MarkerLed& led : model.bodies[0].leds) {
      const auto pixel = camera.project(truth * led.position_m);
      ASSERT_TRUE(pixel);
      observations.push_back(
          {k * 1000, 0, led.id, pixel->x() + noise(random), pixel->y() + noise(random), 1.0});
    }
    const auto estimate = tracker.update(0, observations);
    if (!estimate) continue;
    ++poses;
    if (k >= 250) {
      late_translation_m += (estimate->camera_from_body.translation() - truth.translation()).norm();
      ++late;
    }
  }
  EXPECT_EQ(poses, 500);
  ASSERT_GT(late, 0);
  EXPECT_LT(late_translation_m / late, 0.01) << late_translation_m / late;
}

/// Mean translation error of a square of LEDs crossing the view at 1.5 m/s, 1.2 m away, two
/// of its LEDs seen every millisecond and two (a slower frequency) only every 4 ms, reported
/// in between at their last position: stamped with the time they were seen (`stamped`, as
/// the marker tracker holds them) or with the current time.
double held_leds_error_m(bool stamped) {
  const CameraModel camera = vga();
  MarkerModel model;
  model.bodies.push_back({"square",
                          {{0, 900.0, {0.1, 0.1, 0.0}},
                           {1, 1000.0, {-0.1, 0.1, 0.0}},
                           {2, 250.0, {-0.1, -0.1, 0.0}},
                           {3, 300.0, {0.1, -0.1, 0.0}}}});
  BodyTracker tracker(camera, model);
  std::mt19937_64 random(5);
  std::normal_distribution<double> noise(0.0, 0.1);
  const Eigen::Quaterniond level(
      Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()));
  std::vector<MarkerObservation> last_seen(2);
  double error_m = 0.0;
  int poses = 0;
  for (int k = 0; k < 400; ++k) {
    const std::int64_t t_us = 1000 * k;
    const RigidTransform truth(
        level, Eigen::Vector3d(-0.3 + 1.5e-6 * static_cast<double>(t_us), 0.02, 1.2));
    std::vector<MarkerObservation> observations;
    for (const MarkerLed& led : model.bodies[0].leds) {
      const auto pixel = camera.project(truth * led.position_m);
      EXPECT_TRUE(pixel);
      const MarkerObservation seen{
          t_us, 0, led.id, pixel->x() + noise(random), pixel->y() + noise(random), 1.0};
      if (led.id < 2) {
        observations.push_back(seen);
        continue;
      }
      MarkerObservation& held = last_seen[static_cast<std::size_t>(led.id - 2)];
      if (k % 4 == 0) held = seen;
      observations.push_back(held);
      if (!stamped) observations.back().t_us = t_us;
    }
    const auto estimate = tracker.update(0, observations);
    if (!estimate || k < 100) continue;
    EXPECT_EQ(estimate->t_us, t_us);
    error_m += (estimate->camera_from_body.translation() - truth.translation()).norm();
    ++poses;
  }
  EXPECT_EQ(poses, 300);
  return poses > 0 ? error_m / poses : 1.0;
}

TEST(BodyTracker, LedsHeldFromEarlierWindowsAreFusedAtTheirAge) {
  // Up to 3 ms old, those LEDs are up to 4.6 px behind (600 px/s): fused as if current they
  // drag the pose back; fused at their age (the filter's constant velocity), they do not.
  const double at_their_age_m = held_leds_error_m(true);
  const double as_current_m = held_leds_error_m(false);
  std::printf("held LEDs: %.2f mm at their age, %.2f mm as current\n", 1e3 * at_their_age_m,
              1e3 * as_current_m);
  EXPECT_LT(at_their_age_m, 0.003) << at_their_age_m;
  EXPECT_LT(at_their_age_m, 0.5 * as_current_m) << at_their_age_m << " m against " << as_current_m;
}

struct SlowLedsRun {
  int first_pose_ms;
  int poses;
  int updates;  // from the first pose
  double mean_translation_m;
  double mean_rotation_deg;
  double mean_position_nees;  // squared error against the reported covariance: ~3 if honest
};

/// A square of LEDs slower than the window (as at 100-180 Hz: each seen every 4 to 7 ms, in
/// different windows), crossing the view at 1 m/s, 1.2 m away; in between, the marker tracker
/// reports each again, held, with the time it was seen.
SlowLedsRun slow_leds(const BodyTrackerConfig& config) {
  const CameraModel camera = vga();
  MarkerModel model;
  model.bodies.push_back({"square",
                          {{0, 250.0, {0.1, 0.1, 0.0}},
                           {1, 200.0, {-0.1, 0.1, 0.0}},
                           {2, 167.0, {-0.1, -0.1, 0.0}},
                           {3, 143.0, {0.1, -0.1, 0.0}}}});
  BodyTracker tracker(camera, model, config);
  std::mt19937_64 random(9);
  std::normal_distribution<double> noise(0.0, 0.2);
  const Eigen::Quaterniond level(
      Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()));
  std::vector<std::optional<MarkerObservation>> last_seen(4);
  SlowLedsRun run{-1, 0, 0, 0.0, 0.0, 0.0};
  for (int k = 0; k < 300; ++k) {
    const std::int64_t t_us = 1000 * k;
    const double tilt = 10.0 * kDegree * std::sin(6.0 * 1e-6 * static_cast<double>(t_us));
    const RigidTransform truth(
        level * Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()),
        Eigen::Vector3d(-0.15 + 1e-6 * static_cast<double>(t_us), 0.03, 1.2));
    std::vector<MarkerObservation> observations;
    bool fresh = false;
    for (const MarkerLed& led : model.bodies[0].leds) {
      const auto i = static_cast<std::size_t>(led.id);
      if (k % (4 + led.id) == led.id) {
        const auto pixel = camera.project(truth * led.position_m);
        EXPECT_TRUE(pixel);
        last_seen[i] = {t_us, 0, led.id, pixel->x() + noise(random), pixel->y() + noise(random),
                        1.0};
        fresh = true;
      }
      if (last_seen[i] && t_us - last_seen[i]->t_us < 8000) observations.push_back(*last_seen[i]);
    }
    if (!fresh || observations.size() < 3) continue;  // as the marker tracker reports
    const auto estimate = tracker.update(0, observations);
    if (run.first_pose_ms >= 0) ++run.updates;
    if (!estimate) continue;
    if (run.first_pose_ms < 0) {
      run.first_pose_ms = k;
      run.updates = 1;
    }
    ++run.poses;
    const Eigen::Vector3d error_m = estimate->camera_from_body.translation() - truth.translation();
    run.mean_translation_m += error_m.norm();
    run.mean_position_nees +=
        error_m.dot(estimate->covariance.topLeftCorner<3, 3>().inverse() * error_m);
    run.mean_rotation_deg +=
        rotation_angle_between(estimate->camera_from_body.rotation(), truth.rotation()) / kDegree;
  }
  if (run.poses > 0) {
    run.mean_translation_m /= run.poses;
    run.mean_rotation_deg /= run.poses;
    run.mean_position_nees /= run.poses;
  }
  return run;
}

TEST(BodyTracker, SlowLedsStartFromTheHeldOnesOfTheLastFewMilliseconds) {
  // No window has all four LEDs: a start takes the held ones of the last 3 ms.
  const SlowLedsRun run = slow_leds({});
  std::printf(
      "slow LEDs: first pose at %d ms, %d poses in %d updates, %.2f mm, %.2f deg, NEES %.1f\n",
      run.first_pose_ms, run.poses, run.updates, 1e3 * run.mean_translation_m,
      run.mean_rotation_deg, run.mean_position_nees);
  EXPECT_GE(run.first_pose_ms, 0);
  EXPECT_LE(run.first_pose_ms, 20);
  EXPECT_GE(run.poses, 0.95 * run.updates);
  EXPECT_LT(run.mean_translation_m, 0.003);
  EXPECT_LT(run.mean_rotation_deg, 1.5);
}

/// Mean reprojection offset, in pixels, of a hovering body's slow LED under its tracked poses:
/// the LED is seen every 8 ms, 1.5 px off (its blob only partly lit), and reported held in
/// between; the four others are seen every millisecond.
double held_misread_offset_px() {
  const CameraModel camera = vga();
  MarkerModel model;
  model.bodies.push_back({"square",
                          {{0, 900.0, {0.1, 0.1, 0.0}},
                           {1, 1000.0, {-0.1, 0.1, 0.0}},
                           {2, 1100.0, {-0.1, -0.1, 0.0}},
                           {3, 1200.0, {0.1, -0.1, 0.0}},
                           {4, 125.0, {0.0, 0.0, -0.05}}}});
  BodyTracker tracker(camera, model);
  std::mt19937_64 random(3);
  std::normal_distribution<double> noise(0.0, 0.1);
  const RigidTransform truth(
      Eigen::Quaterniond(Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX())),
      Eigen::Vector3d(0.1, 0.05, 1.2));
  const Eigen::Vector3d slow_m = model.bodies[0].leds[4].position_m;
  const Eigen::Vector2d slow_px = *camera.project(truth * slow_m);
  MarkerObservation held{};
  double offset_px = 0.0;
  int poses = 0;
  for (int k = 0; k < 400; ++k) {
    const std::int64_t t_us = 1000 * k;
    std::vector<MarkerObservation> observations;
    for (const MarkerLed& led : model.bodies[0].leds) {
      const Eigen::Vector2d pixel = *camera.project(truth * led.position_m);
      if (led.id < 4) {
        observations.push_back(
            {t_us, 0, led.id, pixel.x() + noise(random), pixel.y() + noise(random), 1.0});
        continue;
      }
      if (k % 8 == 0) held = {t_us, 0, led.id, pixel.x() + 1.5, pixel.y(), 1.0};
      observations.push_back(held);
    }
    const auto estimate = tracker.update(0, observations);
    if (!estimate || k < 100) continue;
    offset_px += (*camera.project(estimate->camera_from_body * slow_m) - slow_px).norm();
    ++poses;
  }
  EXPECT_EQ(poses, 300);
  return poses > 0 ? offset_px / poses : 100.0;
}

TEST(BodyTracker, AHeldLedCountsOnceNotInEveryWindowItIsReportedIn) {
  // Fused again in each of the 8 windows it is reported in, the misread LED would weigh as
  // much as a fresh one and pull the pose towards its error.
  const double offset_px = held_misread_offset_px();
  std::printf("held misread LED: the pose puts it %.3f px off its true position\n", offset_px);
  EXPECT_LT(offset_px, 0.6);  // 0.73 px when fused in every window
}

/// vga-rig's five LEDs, not in one plane.
MarkerModel vga_rig_model() {
  MarkerModel model;
  model.bodies.push_back({"rig",
                          {{0, 410.0, {0.12, 0.0, -0.02}},
                           {1, 520.0, {0.0, 0.09, -0.05}},
                           {2, 630.0, {-0.10, 0.0, -0.02}},
                           {3, 750.0, {0.0, -0.11, -0.03}},
                           {4, 880.0, {0.03, 0.02, -0.09}}}});
  return model;
}

/// The rig 1.3 m ahead of the camera, facing it.
RigidTransform rig_ahead() {
  return RigidTransform(
      Eigen::Quaterniond(Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(0.0, 0.0, 1.3));
}

/// Rotation error, in degrees, of the first pose of a five-LED rig (vga-rig's layout) 1.3 m
/// away, whose first three windows see four LEDs, one of them misread `misread_px` away (a
/// propeller's blade edges at its frequency), and later windows all five, well read.
double first_pose_error_deg(double misread_px) {
  const CameraModel camera = vga();
  const MarkerModel model = vga_rig_model();
  BodyTracker tracker(camera, model);
  std::mt19937_64 random(4);
  std::normal_distribution<double> noise(0.0, 0.2);
  const RigidTransform truth = rig_ahead();
  for (int k = 0; k < 20; ++k) {
    std::vector<MarkerObservation> observations;
    for (const MarkerLed& led : model.bodies[0].leds) {
      if (k < 3 && led.id == 3) continue;
      const Eigen::Vector2d pixel = *camera.project(truth * led.position_m);
      const double shift_px = k < 3 && led.id == 0 ? misread_px : 0.0;
      observations.push_back({1000 * k, 0, led.id, pixel.x() + shift_px + noise(random),
                              pixel.y() + 0.3 * shift_px + noise(random), 1.0});
    }
    if (const auto estimate = tracker.update(0, observations))
      return rotation_angle_between(estimate->camera_from_body.rotation(), truth.rotation()) /
             kDegree;
  }
  return 180.0;
}

TEST(BodyTracker, AFirstStartThatFitsPoorlyWaitsForBetterLeds) {
  // Four LEDs, one misread: the pose absorbs much of the error (a fit of 1-2 px RMS, within
  // PnP's acceptance) and is tens of degrees off. The start waits for a clean set.
  const double error_deg = first_pose_error_deg(12.0);  // 17 degrees when it did not wait
  std::printf("first pose with a misread LED among four: %.2f deg off\n", error_deg);
  EXPECT_LT(error_deg, 2.0);
  EXPECT_LT(first_pose_error_deg(0.0), 2.0);
}

TEST(BodyTracker, AFilterThatKeepsOnlyOneLedRestartsFromPnp) {
  // The rig turns 60 degrees about its LED 0 between two windows (a stand-in for a filter that
  // has lost its body): LED 0's image stays where the filter expects it, every other LED is far
  // outside its gate. One LED a window is too few for a pose; the filter must not be kept on
  // by it, but restart from PnP on all five.
  const CameraModel camera = vga();
  const MarkerModel model = vga_rig_model();
  BodyTracker tracker(camera, model);
  std::mt19937_64 random(5);
  std::normal_distribution<double> noise(0.0, 0.2);
  const RigidTransform before = rig_ahead();
  const Eigen::Vector3d pivot_m = before * model.bodies[0].leds[0].position_m;
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(60.0 * kDegree, Eigen::Vector3d::UnitY()));
  const RigidTransform after(turn * before.rotation(),
                             pivot_m + turn * (before.translation() - pivot_m));
  constexpr int kTurnWindow = 50;
  int poses_before = 0;
  int first_pose_after = -1;
  double error_deg = 180.0;
  for (int k = 0; k < kTurnWindow + 100 && first_pose_after < 0; ++k) {
    const RigidTransform& truth = k < kTurnWindow ? before : after;
    std::vector<MarkerObservation> observations;
    for (const MarkerLed& led : model.bodies[0].leds) {
      const Eigen::Vector2d pixel = *camera.project(truth * led.position_m);
      observations.push_back(
          {1000 * k, 0, led.id, pixel.x() + noise(random), pixel.y() + noise(random), 1.0});
    }
    const auto estimate = tracker.update(0, observations);
    if (!estimate) continue;
    if (k < kTurnWindow) {
      ++poses_before;
      continue;
    }
    first_pose_after = k - kTurnWindow;
    error_deg =
        rotation_angle_between(estimate->camera_from_body.rotation(), after.rotation()) / kDegree;
  }
  std::printf("first pose %d windows after the turn, %.2f deg off\n", first_pose_after, error_deg);
  EXPECT_GE(poses_before, kTurnWindow - 2);
  ASSERT_GE(first_pose_after, 0);
  EXPECT_LE(first_pose_after, 25);  // restart_after_s is 20 ms
  EXPECT_LT(error_deg, 1.0);
}

TEST(BodyTracker, AnUpdateWhoseLedsTheGateRefusesLeavesTheFiltersPoseToJudgeThemBy) {
  // The square flies; from window 100 three of its LEDs are read 30 px off. The gate refuses
  // them and one LED gives no pose, but the filter still holds the body where it is.
  const CameraModel camera = vga();
  const MarkerModel model = small_square();
  BodyTracker tracker(camera, model);
  const auto observe = [&](int k, double misread_px) {
    const RigidTransform truth = flight(0.001 * k, 0.3, 0.2, 0.5);
    std::vector<MarkerObservation> observations;
    for (const MarkerLed& led : model.bodies[0].leds) {
      const Eigen::Vector2d pixel = *camera.project(truth * led.position_m);
      const double shift_px = led.id == 0 ? 0.0 : misread_px;
      observations.push_back({1000 * k, 0, led.id, pixel.x() + shift_px, pixel.y(), 1.0});
    }
    return observations;
  };
  // The most the pose puts any LED from its true image.
  const auto worst_led_px = [&](const RigidTransform& pose, int k) {
    const RigidTransform truth = flight(0.001 * k, 0.3, 0.2, 0.5);
    double worst = 0.0;
    for (const MarkerLed& led : model.bodies[0].leds)
      worst = std::max(
          worst, (*camera.project(pose * led.position_m) - *camera.project(truth * led.position_m))
                     .norm());
    return worst;
  };
  int poses = 0;
  for (int k = 0; k < 100; ++k) poses += tracker.update(0, observe(k, 0.0)).has_value();
  EXPECT_GE(poses, 95);
  EXPECT_FALSE(tracker.gated_pose(0, 1000 * 98));  // not its last update's time
  for (int k = 100; k < 110; ++k) {
    EXPECT_FALSE(tracker.update(0, observe(k, 30.0)));
    const auto held = tracker.gated_pose(0, 1000 * k);
    ASSERT_TRUE(held) << k;
    EXPECT_LT(worst_led_px(*held, k), 1.0) << k;
    EXPECT_FALSE(tracker.gated_pose(0, 1000 * k + 1));
  }
  // Past restart_after_s (20 ms) without a pose, the body is no longer tracked.
  EXPECT_FALSE(tracker.update(0, observe(135, 30.0)));
  EXPECT_FALSE(tracker.gated_pose(0, 1000 * 135));
}

TEST(BodyTracker, RefusesBadSettings) {
  BodyTrackerConfig bad;
  bad.observation_sigma_px = 0.0;
  EXPECT_THROW(BodyTracker(vga(), small_square(), bad), ConfigError);
  bad = {};
  bad.max_hypotheses = 0;
  EXPECT_THROW(BodyTracker(vga(), small_square(), bad), ConfigError);
  bad = {};
  bad.max_challenge_interval_s = 0.5 * bad.challenge_interval_s;
  EXPECT_THROW(BodyTracker(vga(), small_square(), bad), ConfigError);
  bad = {};
  bad.max_start_rms_px = 0.0;
  EXPECT_THROW(BodyTracker(vga(), small_square(), bad), ConfigError);
  bad = {};
  bad.filter.outvoted_max_miss_sigmas = 0.0;
  EXPECT_THROW(BodyTracker(vga(), small_square(), bad), ConfigError);
  bad = {};
  bad.start_hold_s = -0.001;
  EXPECT_THROW(BodyTracker(vga(), small_square(), bad), ConfigError);
  MarkerModel two_leds = small_square();
  two_leds.bodies[0].leds.resize(2);
  EXPECT_THROW(BodyTracker(vga(), two_leds), ConfigError);
}

}  // namespace
}  // namespace evmocap::pose

namespace evmocap::pose {
namespace {

/// Observations of a 30 cm square of LEDs tumbling in front of a DVS128-like camera.
std::vector<MarkerObservation> tumbling_square(const CameraModel& truth, const MarkerModel& model,
                                               double noise_px) {
  std::mt19937_64 random(7);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<MarkerObservation> observations;
  for (int k = 0; k < 400; ++k) {
    const double t = 0.005 * k;
    const Eigen::Quaterniond q =
        Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(0.7 * std::sin(3.0 * t), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(0.6 * std::cos(2.3 * t), Eigen::Vector3d::UnitY());
    const RigidTransform pose(q, Eigen::Vector3d(0.1 * std::sin(t), 0.05, 0.9 + 0.2 * std::cos(t)));
    for (const MarkerLed& led : model.bodies[0].leds) {
      const auto pixel = truth.project(pose * led.position_m);
      if (!pixel) continue;
      observations.push_back({static_cast<std::int64_t>(k) * 5000, 0, led.id,
                              pixel->x() + noise(random), pixel->y() + noise(random), 1.0});
    }
  }
  return observations;
}

TEST(Intrinsics, AnApproximateFocalLengthIsRefinedFromTheLeds) {
  CameraModel::Config truth_config;
  truth_config.width_px = 128;
  truth_config.height_px = 128;
  truth_config.fx_px = truth_config.fy_px = 115.0;
  truth_config.cx_px = 66.0;
  truth_config.cy_px = 61.0;
  const CameraModel truth(truth_config);
  CameraModel::Config approx = truth_config;
  approx.fx_px = approx.fy_px = 100.0;
  approx.cx_px = approx.cy_px = 63.5;
  MarkerModel model;
  model.bodies.push_back({"rig",
                          {{0, 700.0, {0.15, 0.15, 0.0}},
                           {1, 900.0, {-0.15, 0.15, 0.0}},
                           {2, 1100.0, {-0.15, -0.15, 0.0}},
                           {3, 1300.0, {0.15, -0.15, 0.0}}}});
  const auto observations = tumbling_square(truth, model, 0.1);
  IntrinsicsRefinementConfig config;
  config.max_views = 30;  // enough here, and quick under the sanitizers
  const IntrinsicsRefinement refined =
      refine_intrinsics(CameraModel(approx), model, observations, config);
  ASSERT_TRUE(refined.adopted) << refined.reason;
  EXPECT_NEAR(refined.camera.config().fx_px, 115.0, 2.0);
  EXPECT_NEAR(refined.camera.config().cx_px, 66.0, 2.0);
  EXPECT_NEAR(refined.camera.config().cy_px, 61.0, 2.0);
  EXPECT_LT(refined.rms_after_px, 0.5 * refined.rms_before_px);
  // Too few views: the given camera stays, with the reason.
  const std::vector<MarkerObservation> few(observations.begin(), observations.begin() + 40);
  const IntrinsicsRefinement kept = refine_intrinsics(CameraModel(approx), model, few, config);
  EXPECT_FALSE(kept.adopted);
  EXPECT_NE(kept.reason.find("every LED"), std::string::npos) << kept.reason;
  EXPECT_EQ(kept.camera.config().fx_px, 100.0);
}

}  // namespace
}  // namespace evmocap::pose
