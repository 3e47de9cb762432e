#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/pose/pnp.hpp>
#include <limits>
#include <random>

namespace evmocap::pose {
namespace {

CameraModel dvs128() {
  CameraModel::Config c;
  c.width_px = 128;
  c.height_px = 128;
  c.fx_px = 112.5;
  c.fy_px = 112.5;
  c.cx_px = 63.5;
  c.cy_px = 63.5;
  c.distortion = DistortionModel::kPlumbBob;
  c.coefficients = {-0.08, 0.01, 0.0, 0.0, 0.0};
  return CameraModel(c);
}

MarkerModel square_quad() {
  MarkerModel model;
  model.bodies.push_back({"quad",
                          {{0, 740.0, {0.1, 0.1, -0.02}},
                           {1, 1030.0, {-0.1, 0.1, -0.02}},
                           {2, 1320.0, {-0.1, -0.1, -0.02}},
                           {3, 1610.0, {0.1, -0.1, -0.02}}}});
  return model;
}

std::vector<MarkerObservation> observe(const CameraModel& camera, const MarkerModel& model,
                                       const RigidTransform& camera_from_body, double noise_px,
                                       std::mt19937_64& random, int skip = -1) {
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<MarkerObservation> observations;
  for (const MarkerLed& led : model.bodies[0].leds) {
    if (led.id == skip) continue;
    const auto pixel = camera.project(camera_from_body * led.position_m);
    EXPECT_TRUE(pixel);
    observations.push_back(
        {1000, 0, led.id, pixel->x() + noise(random), pixel->y() + noise(random), 1.0});
  }
  return observations;
}

RigidTransform pose(double roll_deg, double pitch_deg, double yaw_deg, Eigen::Vector3d t) {
  const double d = 3.14159265358979323846 / 180.0;
  const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw_deg * d, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(pitch_deg * d, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(roll_deg * d, Eigen::Vector3d::UnitX());
  return RigidTransform(q, t);
}

TEST(Pnp, RecoversAKnownPoseThroughTheLens) {
  const CameraModel camera = dvs128();
  const MarkerModel model = square_quad();
  std::mt19937_64 random(1);
  // The camera looks up at the drone's underside: body z points toward the camera's -z.
  for (const auto& truth : {pose(180, 0, 10, {0.0, 0.0, 1.0}), pose(170, 8, -30, {0.2, -0.1, 1.3}),
                            pose(195, -12, 75, {-0.3, 0.25, 1.1})}) {
    PnpSolver solver(camera, model);
    const auto estimate = solver.solve(0, observe(camera, model, truth, 0.0, random));
    ASSERT_TRUE(estimate);
    EXPECT_LT((estimate->camera_from_body.translation() - truth.translation()).norm(), 1e-6);
    EXPECT_LT(rotation_angle_between(estimate->camera_from_body.rotation(), truth.rotation()),
              1e-6);
    EXPECT_EQ(estimate->markers_used, 4);
    EXPECT_LT(estimate->reprojection_rms_px, 1e-6);
    EXPECT_EQ(estimate->t_us, 1000);
  }
}

TEST(Pnp, OneMisreadLedOfFiveIsLeftOut) {
  const CameraModel camera = dvs128();
  MarkerModel model;
  model.bodies.push_back({"rig",
                          {{0, 2100.0, {0.12, 0.0, -0.02}},
                           {1, 2600.0, {0.0, 0.09, -0.05}},
                           {2, 3100.0, {-0.10, 0.0, -0.02}},
                           {3, 3700.0, {0.0, -0.11, -0.03}},
                           {4, 4300.0, {0.03, 0.02, -0.09}}}});
  std::mt19937_64 random(3);
  for (const auto& truth : {pose(180, 0, 10, {0.0, 0.0, 1.0}), pose(170, 8, -30, {0.1, -0.1, 1.2})})
    for (int misread = 0; misread < 5; ++misread) {
      // Another LED's blob, 9 px away, taken for this one.
      std::vector<MarkerObservation> observations = observe(camera, model, truth, 0.0, random);
      observations[static_cast<std::size_t>(misread)].u_px += 6.0;
      observations[static_cast<std::size_t>(misread)].v_px -= 7.0;
      PnpSolver solver(camera, model);
      const auto estimate = solver.solve(0, observations);
      ASSERT_TRUE(estimate);
      EXPECT_LT((estimate->camera_from_body.translation() - truth.translation()).norm(), 1e-6);
      EXPECT_LT(rotation_angle_between(estimate->camera_from_body.rotation(), truth.rotation()),
                1e-6);
      EXPECT_EQ(estimate->markers_used, 4);
      // Without leaving one out, the fit of all five is refused or off.
      PnpConfig all_five;
      all_five.outlier_rms_px = std::numeric_limits<double>::infinity();
      PnpSolver plain(camera, model, all_five);
      const auto spoilt = plain.solve(0, observations);
      if (spoilt) {
        EXPECT_GT((spoilt->camera_from_body.translation() - truth.translation()).norm(), 1e-3);
      }
    }
}

TEST(Pnp, FourLedsNearlyInOnePlaneGiveTheirMirrorPoseToo) {
  // Five LEDs, the fifth 6 cm off the others' plane (which is 1 cm thick), at 2.5 m and 12
  // degrees off the optical axis, the fifth out of view: the four left fit a pose and its mirror
  // about the line of sight almost equally, and both must be among the solutions.
  CameraModel::Config c;
  c.width_px = 346;
  c.height_px = 260;
  c.fx_px = c.fy_px = 250.0;
  c.cx_px = 172.5;
  c.cy_px = 129.5;
  const CameraModel camera(c);
  MarkerModel model;
  model.bodies.push_back({"quad",
                          {{0, 1150.0, {0.12, 0.0, 0.0}},
                           {1, 1475.0, {0.0, 0.12, 0.0}},
                           {2, 1890.0, {-0.12, 0.0, 0.01}},
                           {3, 2330.0, {0.0, -0.12, 0.0}},
                           {4, 2820.0, {0.05, 0.04, -0.06}}}});
  std::mt19937_64 random(5);
  const RigidTransform truth = pose(185, 4, 20, {0.5, 0.2, 2.5});
  PnpSolver solver(camera, model);
  const std::vector<PoseEstimate> solutions =
      solver.solutions(0, observe(camera, model, truth, 0.0, random, 4));
  ASSERT_GE(solutions.size(), 2u);
  constexpr double kDegree = 3.14159265358979323846 / 180.0;
  const auto off_deg = [&](const PoseEstimate& s) {
    return rotation_angle_between(s.camera_from_body.rotation(), truth.rotation()) / kDegree;
  };
  EXPECT_LT(off_deg(solutions.front()), 0.01);
  const bool mirror = std::any_of(solutions.begin() + 1, solutions.end(), [&](const auto& s) {
    return off_deg(s) > 5.0 && s.reprojection_rms_px < 0.5;
  });
  EXPECT_TRUE(mirror);
  for (const PoseEstimate& s : solutions)
    std::printf("solution %.2f deg off, %.3f px\n", off_deg(s), s.reprojection_rms_px);
}

TEST(Pnp, ThreeMarkersFollowFromThePreviousPose) {
  const CameraModel camera = dvs128();
  const MarkerModel model = square_quad();
  std::mt19937_64 random(2);
  PnpSolver solver(camera, model);
  EXPECT_FALSE(solver.solve(0, observe(camera, model, pose(180, 0, 0, {0, 0, 1}), 0.0, random, 3)))
      << "three markers and no previous pose: ambiguous";
  RigidTransform truth = pose(180, 0, 0, {0, 0, 1});
  ASSERT_TRUE(solver.solve(0, observe(camera, model, truth, 0.0, random)));
  truth = pose(177, 3, 2, {0.01, 0.0, 1.01});
  const auto estimate = solver.solve(0, observe(camera, model, truth, 0.0, random, 2));
  ASSERT_TRUE(estimate);
  EXPECT_EQ(estimate->markers_used, 3);
  EXPECT_LT((estimate->camera_from_body.translation() - truth.translation()).norm(), 1e-5);
}

TEST(Pnp, NoisyPixelsGiveCentimetreErrorsAtOneMetre) {
  const CameraModel camera = dvs128();
  const MarkerModel model = square_quad();
  std::mt19937_64 random(3);
  PnpSolver solver(camera, model);
  const RigidTransform truth = pose(180, 5, 20, {0.05, 0.05, 1.0});
  double sum = 0.0;
  int count = 0;
  for (int i = 0; i < 200; ++i) {
    const auto estimate = solver.solve(0, observe(camera, model, truth, 0.2, random));
    if (!estimate) continue;
    sum += (estimate->camera_from_body.translation() - truth.translation()).norm();
    ++count;
  }
  EXPECT_GT(count, 190);
  EXPECT_LT(sum / count, 0.02);  // 0.2 px of noise at f = 112 px and 1 m
}

TEST(Pnp, RefusesBadInput) {
  MarkerModel two;
  two.bodies.push_back({"stick", {{0, 700.0, {0, 0, 0}}, {1, 800.0, {0.1, 0, 0}}}});
  EXPECT_THROW(PnpSolver(dvs128(), two), ConfigError);
  PnpSolver solver(dvs128(), square_quad());
  const std::vector<MarkerObservation> unknown = {
      {0, 0, 7, 10, 10, 1}, {0, 0, 8, 20, 20, 1}, {0, 0, 9, 30, 10, 1}, {0, 0, 10, 5, 5, 1}};
  EXPECT_FALSE(solver.solve(0, unknown));
}

}  // namespace
}  // namespace evmocap::pose
