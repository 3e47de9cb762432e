#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/error.hpp>

namespace evmocap {
namespace {

CameraModel::Config vga(DistortionModel model, std::vector<double> coefficients) {
  CameraModel::Config c;
  c.width_px = 640;
  c.height_px = 480;
  c.fx_px = 500;
  c.fy_px = 500;
  c.cx_px = 320;
  c.cy_px = 240;
  c.distortion = model;
  c.coefficients = std::move(coefficients);
  return c;
}

TEST(CameraModel, PlumbBobProjectionMatchesHandComputation) {
  // x = 0.2, y = 0.1: r2 = 0.05, radial = 1.005025,
  // xd = 0.201005 + 2 p1 x y (0.00004) + p2 (r2 + 2x^2) (0.00026) = 0.201305
  // yd = 0.1005025 + p1 (r2 + 2y^2) (0.00007) + 2 p2 x y (0.00008) = 0.1006525
  const CameraModel cam(vga(DistortionModel::kPlumbBob, {0.1, 0.01, 0.001, 0.002, 0.0}));
  const auto px = cam.project({0.2, 0.1, 1.0});
  ASSERT_TRUE(px);
  EXPECT_NEAR(px->x(), 420.6525, 1e-9);
  EXPECT_NEAR(px->y(), 290.32625, 1e-9);
  // The same point twice as far along the ray projects to the same pixel.
  EXPECT_NEAR((*cam.project({0.4, 0.2, 2.0}) - *px).norm(), 0.0, 1e-9);
}

TEST(CameraModel, EquidistantProjectionMatchesHandComputation) {
  // theta = pi/4, theta_d = theta (1 + 0.1 theta^2) = 0.8338454707104168
  CameraModel::Config c = vga(DistortionModel::kEquidistant, {0.1, 0, 0, 0});
  c.fx_px = c.fy_px = 400;
  const CameraModel cam(c);
  const auto px = cam.project({1.0, 0.0, 1.0});
  ASSERT_TRUE(px);
  EXPECT_NEAR(px->x(), 653.5381882841667, 1e-9);
  EXPECT_NEAR(px->y(), 240.0, 1e-12);
}

TEST(CameraModel, PinholeWithoutDistortion) {
  const CameraModel cam(vga(DistortionModel::kNone, {}));
  const auto px = cam.project({0.5, -0.25, 2.0});
  ASSERT_TRUE(px);
  EXPECT_DOUBLE_EQ(px->x(), 320 + 500 * 0.25);
  EXPECT_DOUBLE_EQ(px->y(), 240 - 500 * 0.125);
  EXPECT_FALSE(cam.project({0, 0, -1}).has_value());
}

class CameraRoundTrip : public ::testing::TestWithParam<CameraModel::Config> {};

TEST_P(CameraRoundTrip, UnprojectInvertsProjectAcrossTheImage) {
  const CameraModel cam(GetParam());
  for (int v = 0; v <= 480; v += 40) {
    for (int u = 0; u <= 640; u += 40) {
      const Eigen::Vector2d pixel(u, v);
      const Eigen::Vector3d ray = cam.unproject(pixel);
      EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
      const auto back = cam.project(ray * 1.7);
      ASSERT_TRUE(back);
      EXPECT_NEAR((*back - pixel).norm(), 0.0, 1e-7) << "pixel " << u << "," << v;
      const auto ideal = cam.undistort_pixel(pixel);
      ASSERT_TRUE(ideal);
      // The ideal pixel is where a pinhole with the same K sees the ray.
      const Eigen::Vector2d pinhole = cam.normalized_to_pixel(ray.head<2>() / ray.z());
      EXPECT_NEAR((*ideal - pinhole).norm(), 0.0, 1e-9);
    }
  }
}

TEST_P(CameraRoundTrip, DistortionJacobianMatchesCentralDifferences) {
  const CameraModel cam(GetParam());
  for (double y = -0.6; y <= 0.6; y += 0.3)
    for (double x = -0.8; x <= 0.8; x += 0.4) {
      const Eigen::Vector2d p(x, y);
      const Eigen::Matrix2d analytic = cam.distortion_jacobian(p);
      constexpr double h = 1e-6;
      for (int axis = 0; axis < 2; ++axis) {
        const Eigen::Vector2d step = h * Eigen::Vector2d::Unit(axis);
        const Eigen::Vector2d numeric =
            (cam.distort_normalized(p + step) - cam.distort_normalized(p - step)) / (2.0 * h);
        EXPECT_NEAR((analytic.col(axis) - numeric).norm(), 0.0, 1e-6)
            << "at " << x << "," << y << ", axis " << axis;
      }
    }
}

INSTANTIATE_TEST_SUITE_P(
    Models, CameraRoundTrip,
    ::testing::Values(vga(DistortionModel::kNone, {}),
                      vga(DistortionModel::kPlumbBob, {-0.28, 0.07, 0.0005, -0.0003, 0.0}),
                      vga(DistortionModel::kPlumbBob, {0.1, -0.02, 0.001, 0.001, 0.003}),
                      vga(DistortionModel::kPlumbBob, {0.1, 0.01, 0, 0, 0.001, 0.05, 0.01, 0.002}),
                      vga(DistortionModel::kEquidistant, {0.05, -0.01, 0.002, -0.0003})));

TEST(CameraModel, RejectsInvalidConfigurationNamingTheField) {
  auto bad = vga(DistortionModel::kNone, {});
  bad.fx_px = 0;
  try {
    CameraModel{bad};
    FAIL() << "no exception";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "fx");
  }
  bad = vga(DistortionModel::kPlumbBob, {0.1, 0.2, 0.3});
  EXPECT_THROW(CameraModel{bad}, ConfigError);
  bad = vga(DistortionModel::kEquidistant, {0.1, 0.2, 0.3, 0.4, 0.5});
  EXPECT_THROW(CameraModel{bad}, ConfigError);
  bad = vga(DistortionModel::kNone, {0.1});
  EXPECT_THROW(CameraModel{bad}, ConfigError);
  bad = vga(DistortionModel::kNone, {});
  bad.width_px = 0;
  EXPECT_THROW(CameraModel{bad}, ConfigError);
  bad = vga(DistortionModel::kNone, {});
  bad.cx_px = std::nan("");
  EXPECT_THROW(CameraModel{bad}, ConfigError);
}

TEST(CameraModel, DistortionModelNames) {
  EXPECT_EQ(distortion_model_from_string("plumb_bob"), DistortionModel::kPlumbBob);
  EXPECT_EQ(distortion_model_from_string("rational_polynomial"), DistortionModel::kPlumbBob);
  EXPECT_EQ(distortion_model_from_string("radtan"), DistortionModel::kPlumbBob);
  EXPECT_EQ(distortion_model_from_string("equidistant"), DistortionModel::kEquidistant);
  EXPECT_EQ(distortion_model_from_string("fisheye"), DistortionModel::kEquidistant);
  EXPECT_FALSE(distortion_model_from_string("mei").has_value());
  EXPECT_EQ(to_string(DistortionModel::kPlumbBob), "plumb_bob");
}

TEST(CameraModel, FisheyeProjectsBeyondNinetyDegrees) {
  const CameraModel cam(vga(DistortionModel::kEquidistant, {0, 0, 0, 0}));
  const auto px = cam.project({1.0, 0.0, -0.2});  // 101° off-axis
  ASSERT_TRUE(px);
  const Eigen::Vector3d ray = cam.unproject(*px);
  EXPECT_NEAR((ray - Eigen::Vector3d(1.0, 0.0, -0.2).normalized()).norm(), 0.0, 1e-9);
  EXPECT_FALSE(cam.undistort_pixel(*px).has_value());
}

}  // namespace
}  // namespace evmocap
