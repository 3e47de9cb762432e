#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <evmocap/mot/box_to_world.hpp>

namespace evmocap::mot {
namespace {

/// A VGA camera 2.8 m above the floor looking straight down, with barrel distortion.
struct CeilingCamera {
  CameraModel camera{CameraModel::Config{640,
                                         480,
                                         500.0,
                                         500.0,
                                         320.0,
                                         240.0,
                                         0.0,
                                         DistortionModel::kPlumbBob,
                                         {-0.2, 0.05, 0.0, 0.0}}};
  // Camera z (forward) is world -z; camera x is world x, camera y is world -y.
  RigidTransform world_from_camera{
      Eigen::Quaterniond(Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX())),
      Eigen::Vector3d(0.1, -0.2, 2.8)};

  /// The box a drone of `width_m` centred at `world_m` makes (about: its centre's pixel,
  /// f * width / depth wide).
  [[nodiscard]] ImageBox box_of(const Eigen::Vector3d& world_m, double width_m) const {
    const Eigen::Vector3d in_camera = world_from_camera.inverse() * world_m;
    const Eigen::Vector2d pixel = *camera.project(in_camera);
    const double half = 0.5 * 500.0 * width_m / in_camera.z();
    return {pixel.x() - half, pixel.y() - half, pixel.x() + half, pixel.y() + half};
  }
};

TEST(BoxToWorld, ACentreOnTheFlightPlaneComesBackWhereItWas) {
  const CeilingCamera c;
  WorldPlacement placement;
  placement.world_from_camera = c.world_from_camera;
  placement.plane_z_m = 0.8;
  for (const Eigen::Vector3d& truth :
       {Eigen::Vector3d(0.0, 0.0, 0.8), Eigen::Vector3d(0.9, -0.7, 0.8),
        Eigen::Vector3d(-1.0, 0.8, 0.8)}) {
    const auto at = box_to_world(c.camera, placement, c.box_of(truth, 0.18));
    ASSERT_TRUE(at.has_value());
    EXPECT_NEAR((*at - truth).norm(), 0.0, 1e-6) << truth.transpose();
  }
}

TEST(BoxToWorld, TheBoxSizeGivesTheRangeOfADroneOfKnownWidth) {
  const CeilingCamera c;
  WorldPlacement placement;
  placement.world_from_camera = c.world_from_camera;
  placement.drone_width_m = 0.18;
  for (const Eigen::Vector3d& truth :
       {Eigen::Vector3d(0.0, 0.0, 0.5), Eigen::Vector3d(0.4, 0.3, 1.5)}) {
    const auto at = box_to_world(c.camera, placement, c.box_of(truth, 0.18));
    ASSERT_TRUE(at.has_value());
    EXPECT_NEAR((*at - truth).norm(), 0.0, 1e-6) << truth.transpose();
  }
}

TEST(BoxToWorld, NoPlaceWithoutAPlaneOrWidthOrBehindTheCamera) {
  const CeilingCamera c;
  WorldPlacement placement;
  placement.world_from_camera = c.world_from_camera;
  const ImageBox box{300, 220, 340, 260};
  EXPECT_FALSE(box_to_world(c.camera, placement, box).has_value());
  placement.plane_z_m = 3.5;  // above the camera: the ray going down never meets it
  EXPECT_FALSE(box_to_world(c.camera, placement, box).has_value());
}

}  // namespace
}  // namespace evmocap::mot
