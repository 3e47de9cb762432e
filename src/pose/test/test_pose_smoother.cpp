#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/pose/pose_smoother.hpp>
#include <numbers>
#include <random>

namespace evmocap::pose {
namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

CameraModel dvs128() {
  CameraModel::Config c;
  c.width_px = 128;
  c.height_px = 128;
  c.fx_px = c.fy_px = 90.0;
  c.cx_px = 64.5;
  c.cy_px = 63.0;
  c.distortion = DistortionModel::kPlumbBob;
  c.coefficients = {-0.3, 0.1, 0.0, 0.0, 0.0};
  return CameraModel(c);
}

MarkerModel square() {
  MarkerModel model;
  model.bodies.push_back({"quad",
                          {{0, 740.0, {0.1, 0.1, -0.02}},
                           {1, 1030.0, {-0.1, 0.1, -0.02}},
                           {2, 1320.0, {-0.1, -0.1, -0.02}},
                           {3, 1610.0, {0.1, -0.1, -0.02}}}});
  return model;
}

/// A quadrotor circling 1.2 m above a camera that looks up: its tilt is the one its
/// acceleration asks for (thrust along body z against gravity), as the smoother's prior has it.
RigidTransform circling(double t_s) {
  const double w = 2.0 * std::numbers::pi / 4.0;
  const double r = 0.25;
  const Eigen::Vector3d p(r * std::cos(w * t_s), r * std::sin(w * t_s), 1.2);
  const Eigen::Vector3d a(-r * w * w * std::cos(w * t_s), -r * w * w * std::sin(w * t_s), 0.0);
  const Eigen::Vector3d thrust = (a + Eigen::Vector3d(0.0, 0.0, 9.81)).normalized();
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(0.3 * t_s, Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond tilt =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), thrust);
  return RigidTransform(tilt * yaw, p);  // the camera frame is the world's: z up
}

/// Rows of exact projections every 10 ms, plus white noise of `sigma_px`.
std::vector<MarkerObservation> rows(double duration_s, double sigma_px, std::uint64_t seed = 1) {
  const CameraModel camera = dvs128();
  const MarkerModel model = square();
  std::mt19937_64 random(seed);
  std::normal_distribution<double> noise(0.0, sigma_px);
  std::vector<MarkerObservation> out;
  for (int k = 1; k * 0.01 < duration_s; ++k) {
    const double t_s = k * 0.01;
    const RigidTransform pose = circling(t_s);
    for (const MarkerLed& led : model.bodies[0].leds) {
      const auto pixel = camera.project(pose * led.position_m);
      out.push_back({static_cast<std::int64_t>(std::llround(t_s * 1e6)), 0, led.id,
                     pixel->x() + noise(random), pixel->y() + noise(random), 1.0});
    }
  }
  return out;
}

double tilt_error_deg(const RigidTransform& estimate, const RigidTransform& truth) {
  const Eigen::Vector3d a = estimate.rotation() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d b = truth.rotation() * Eigen::Vector3d::UnitZ();
  return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) / kDegree;
}

TEST(PoseSmoother, ExactObservationsGiveExactPosesAndGravity) {
  const PoseSmoother smoother(dvs128(), square());
  const std::vector<MarkerObservation> observations = rows(4.0, 0.0);
  const SmootherResult result = smoother.smooth(observations);
  ASSERT_EQ(result.poses.size(), observations.size() / 4);
  double worst_m = 0.0;
  double worst_deg = 0.0;
  for (const PoseEstimate& p : result.poses) {
    const RigidTransform truth = circling(static_cast<double>(p.t_us) * 1e-6);
    worst_m = std::max(worst_m, (p.camera_from_body.translation() - truth.translation()).norm());
    worst_deg =
        std::max(worst_deg,
                 rotation_angle_between(p.camera_from_body.rotation(), truth.rotation()) / kDegree);
  }
  EXPECT_LT(worst_m, 0.002);
  EXPECT_LT(worst_deg, 0.5);
  const SmoothedBody& body = result.bodies[0];
  EXPECT_LT(std::acos(-body.gravity_camera.z()) / kDegree, 0.5);
  EXPECT_LT(body.pixel_sigma_px, 0.05);  // read off the residuals: the pixels are exact
  EXPECT_EQ(body.abstained, 0u);
  for (const ObservationVerdict v : result.verdicts) EXPECT_EQ(v, ObservationVerdict::kUsed);
}

TEST(PoseSmoother, TheTiltComesFromTheMotionWhereOneImageHardlyShowsIt) {
  // 1 px of noise on a 15 px square: one image's tilt is tens of degrees off; the path's
  // acceleration, through the quadrotor's physics, gives it to a few.
  PoseSmootherConfig quadrotor;
  PoseSmootherConfig smooth;
  smooth.motion_prior = MotionPrior::kSmooth;
  const std::vector<MarkerObservation> observations = rows(8.0, 1.0, 3);
  double mean_deg[2] = {0.0, 0.0};
  for (int i = 0; i < 2; ++i) {
    const PoseSmoother smoother(dvs128(), square(), i == 0 ? quadrotor : smooth);
    const SmootherResult result = smoother.smooth(observations);
    ASSERT_GT(result.poses.size(), 700u);
    for (const PoseEstimate& p : result.poses)
      mean_deg[i] +=
          tilt_error_deg(p.camera_from_body, circling(static_cast<double>(p.t_us) * 1e-6));
    mean_deg[i] /= static_cast<double>(result.poses.size());
  }
  EXPECT_LT(mean_deg[0], 2.5);
  EXPECT_GT(mean_deg[1], 2.0 * mean_deg[0]);
}

TEST(PoseSmoother, StaleRepeatsSwapsAndJumpsAreLeftOut) {
  std::vector<MarkerObservation> observations = rows(3.0, 0.3, 5);
  const auto at = [&](int row, int led) -> MarkerObservation& {
    return observations[static_cast<std::size_t>(4 * row + led)];
  };
  // LED 1 repeats its value for three rows; LEDs 0 and 3 swap labels for two rows (a diagonal
  // pair mirrors the square); LED 2 jumps 30 px for four rows.
  for (int row = 101; row <= 103; ++row) {
    at(row, 1).u_px = at(100, 1).u_px;
    at(row, 1).v_px = at(100, 1).v_px;
  }
  for (int row = 150; row <= 151; ++row)
    std::swap(at(row, 0).u_px, at(row, 2).u_px), std::swap(at(row, 0).v_px, at(row, 2).v_px);
  for (int row = 200; row <= 203; ++row) at(row, 2).u_px += 30.0;
  const PoseSmoother smoother(dvs128(), square());
  const SmootherResult result = smoother.smooth(observations);
  const auto verdict = [&](int row, int led) {
    return result.verdicts[static_cast<std::size_t>(4 * row + led)];
  };
  for (int row = 101; row <= 103; ++row) EXPECT_EQ(verdict(row, 1), ObservationVerdict::kStale);
  for (int row = 150; row <= 151; ++row) {
    EXPECT_EQ(verdict(row, 0), ObservationVerdict::kSwapped);
    EXPECT_EQ(verdict(row, 2), ObservationVerdict::kSwapped);
  }
  for (int row = 200; row <= 203; ++row) EXPECT_EQ(verdict(row, 2), ObservationVerdict::kOutlier);
  std::size_t left_out = 0;
  for (const ObservationVerdict v : result.verdicts) left_out += v != ObservationVerdict::kUsed;
  EXPECT_EQ(left_out, 3u + 4u + 4u);
  // The poses of those rows are as good as the others'.
  for (const PoseEstimate& p : result.poses) {
    const RigidTransform truth = circling(static_cast<double>(p.t_us) * 1e-6);
    EXPECT_LT((p.camera_from_body.translation() - truth.translation()).norm(), 0.02) << p.t_us;
  }
}

TEST(PoseSmoother, AWrongLockAfterAGapIsLeftOutThoughItsRowsArePaused) {
  // After a gap, a tracker may lock on wrongly for a few rows. Here, after 0.3 s without
  // observations, two rows come with the labels cycled (a consistent square, turned by 90
  // degrees), then a pause of 0.1 s, then two more such rows; after another gap, two rows
  // whose LEDs are all off, two of them by less than the rejection distance.
  std::vector<MarkerObservation> all = rows(4.0, 0.3, 7);
  std::vector<MarkerObservation> observations;
  const auto row_of = [](const MarkerObservation& o) {
    return static_cast<int>(std::lround(static_cast<double>(o.t_us) * 1e-4));
  };
  std::vector<std::size_t> misread;  // indices into observations
  for (std::size_t i = 0; i < all.size(); i += 4) {
    const int row = row_of(all[i]);
    if ((row >= 150 && row < 180) || (row >= 182 && row < 192) || (row >= 250 && row < 280))
      continue;
    const bool cycled = row == 180 || row == 181 || row == 192 || row == 193;
    const bool off = row == 280 || row == 281;
    for (int led = 0; led < 4; ++led) {
      MarkerObservation o = all[i + static_cast<std::size_t>(led)];
      if (cycled) {
        const MarkerObservation& next = all[i + static_cast<std::size_t>((led + 1) % 4)];
        o.u_px = next.u_px;
        o.v_px = next.v_px;
      }
      if (off) {
        o.u_px += led % 2 == 0 ? 3.0 : 9.0;
        o.v_px += led % 2 == 0 ? -1.5 : 4.0;
      }
      if (cycled || off) misread.push_back(observations.size());
      observations.push_back(o);
    }
  }
  const PoseSmoother smoother(dvs128(), square());
  const SmootherResult result = smoother.smooth(observations);
  for (const std::size_t i : misread)
    EXPECT_NE(result.verdicts[i], ObservationVerdict::kUsed) << "row " << row_of(observations[i]);
  for (const PoseEstimate& p : result.poses) {
    const RigidTransform truth = circling(static_cast<double>(p.t_us) * 1e-6);
    EXPECT_LT(rotation_angle_between(p.camera_from_body.rotation(), truth.rotation()) / kDegree,
              10.0)
        << "row " << p.t_us / 10000;
  }
}

TEST(PoseSmoother, AbstainsWhereTheWindowCannotDecide) {
  // A lone row of two LEDs, far from any other: no pose can be decided from it.
  std::vector<MarkerObservation> observations = rows(2.0, 0.3, 7);
  const RigidTransform pose = circling(3.0);
  const CameraModel camera = dvs128();
  for (int id = 0; id < 2; ++id) {
    const auto pixel =
        camera.project(pose * square().bodies[0].leds[static_cast<std::size_t>(id)].position_m);
    observations.push_back({3000000, 0, id, pixel->x(), pixel->y(), 1.0});
  }
  const PoseSmoother smoother(dvs128(), square());
  const SmootherResult result = smoother.smooth(observations);
  EXPECT_EQ(result.bodies[0].abstained, 1u);
  EXPECT_LT(result.poses.back().t_us, 3000000);
  // Every pose given carries its covariance.
  for (const PoseEstimate& p : result.poses) {
    EXPECT_GT(p.covariance(0, 0), 0.0);
    EXPECT_LT(std::sqrt(p.covariance(5, 5)), 8.0 * kDegree);
  }
}

/// A flip's start: face-on 1.2 m above the camera, then turning ever faster (to 10 rad/s in
/// 0.3 s) about a horizontal axis at `heading_rad`.
RigidTransform flip_start(double t_s, double heading_rad) {
  const Eigen::Vector3d axis(std::cos(heading_rad), std::sin(heading_rad), 0.0);
  const double angle_rad = 0.5 * (10.0 / 0.3) * t_s * t_s;
  return RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, axis)),
                        Eigen::Vector3d(0.05, -0.03, 1.2));
}

TEST(PoseSmoother, AFlipsStartIsNotLeftOnItsMirror) {
  // Face-on, a square's pose and its mirror meet; as the flip tilts it away they part, and a
  // solve started on the wrong branch stays there unless the mirror is tried. Twenty flip
  // starts of 0.3 s, 1 s apart, with 0.6 px of noise.
  const CameraModel camera = dvs128();
  const MarkerModel model = square();
  std::mt19937_64 random(11);
  std::normal_distribution<double> noise(0.0, 0.6);
  std::vector<MarkerObservation> observations;
  std::vector<std::pair<double, double>> starts;  // t_s, heading_rad
  for (int flip = 0; flip < 20; ++flip) {
    const double start_s = 1.0 + flip;
    const double heading_rad = 0.7 * flip;
    starts.emplace_back(start_s, heading_rad);
    for (int row = 0; row < 30; ++row) {
      const double t_s = start_s + 0.01 * row;
      const RigidTransform pose = flip_start(t_s - start_s, heading_rad);
      for (const MarkerLed& led : model.bodies[0].leds) {
        const auto pixel = camera.project(pose * led.position_m);
        observations.push_back({std::llround(t_s * 1e6), 0, led.id, pixel->x() + noise(random),
                                pixel->y() + noise(random), 1.0});
      }
    }
  }
  const PoseSmoother smoother(camera, model);
  const SmootherResult result = smoother.smooth(observations);
  // Of 600 times, those the window cannot decide (and the rows the solve would turn faster
  // than a drone turns, at the ends) are abstained from.
  ASSERT_GT(result.poses.size(), 480u);
  std::size_t bad = 0;
  for (const PoseEstimate& p : result.poses) {
    const double t_s = static_cast<double>(p.t_us) * 1e-6;
    const auto& [start_s, heading_rad] = starts[static_cast<std::size_t>(t_s - 0.5)];
    const RigidTransform truth = flip_start(t_s - start_s, heading_rad);
    bad += rotation_angle_between(p.camera_from_body.rotation(), truth.rotation()) > 20.0 * kDegree;
  }
  const double bad_share = static_cast<double>(bad) / static_cast<double>(result.poses.size());
  RecordProperty("bad_share", ::testing::PrintToString(bad_share));
  EXPECT_LT(bad_share, 0.05);
}

TEST(PoseSmoother, RefusesBadSettingsAndObservationsOutOfOrder) {
  PoseSmootherConfig bad;
  bad.pixel_sigma_px = 0.0;
  EXPECT_THROW(PoseSmoother(dvs128(), square(), bad), ConfigError);
  bad = {};
  bad.knot_s = 1.0;
  EXPECT_THROW(PoseSmoother(dvs128(), square(), bad), ConfigError);
  bad = {};
  bad.gravity_camera = Eigen::Vector3d::Zero();
  EXPECT_THROW(PoseSmoother(dvs128(), square(), bad), ConfigError);
  bad.gravity_camera = Eigen::Vector3d(0.0, std::nan(""), 1.0);
  EXPECT_THROW(PoseSmoother(dvs128(), square(), bad), ConfigError);
  bad = {};
  bad.bias_sigma_px = -0.1;
  EXPECT_THROW(PoseSmoother(dvs128(), square(), bad), ConfigError);
  bad = {};
  bad.bias_correlation_s = 0.0;
  EXPECT_THROW(PoseSmoother(dvs128(), square(), bad), ConfigError);
  std::vector<MarkerObservation> observations = rows(0.5, 0.0);
  std::swap(observations.front(), observations.back());
  const PoseSmoother smoother(dvs128(), square());
  EXPECT_THROW((void)smoother.smooth(observations), ConfigError);
  EXPECT_TRUE(smoother.smooth({}).poses.empty());
}

}  // namespace
}  // namespace evmocap::pose
