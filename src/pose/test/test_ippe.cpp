#include <gtest/gtest.h>

#include <evmocap/pose/ippe.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <random>
#include <vector>

namespace evmocap::pose {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

struct Scene {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> normalized;
  RigidTransform truth;
};

/// A planar layout of `count` points, on a plane that is tilted in the body frame and off its
/// origin, seen from 0.5-4 m at a random attitude and place in a 90-degree field of view.
Scene random_scene(std::mt19937_64& random, int count, double noise) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::normal_distribution<double> gauss(0.0, noise);
  Scene s;
  const Eigen::Quaterniond plane_tilt =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * unit(random), Eigen::Vector3d::UnitX())) *
      Eigen::AngleAxisd(0.5 * unit(random), Eigen::Vector3d::UnitY());
  const Eigen::Vector3d plane_offset(0.05 * unit(random), 0.05 * unit(random), 0.05 * unit(random));
  for (int i = 0; i < count; ++i)
    s.points.push_back(plane_tilt * Eigen::Vector3d(0.15 * unit(random), 0.15 * unit(random), 0.0) +
                       plane_offset);
  const double depth_m = 2.25 + 1.75 * unit(random);
  // Facing the camera within 60 degrees, so that every point is in front of it.
  const Eigen::Vector3d axis = Eigen::Vector3d(unit(random), unit(random), 0.0).normalized();
  const Eigen::Quaterniond attitude(Eigen::AngleAxisd(60.0 * kDegree * unit(random), axis));
  s.truth = RigidTransform(
      attitude * plane_tilt.conjugate(),
      Eigen::Vector3d(0.7 * depth_m * unit(random), 0.7 * depth_m * unit(random), depth_m));
  for (const auto& p : s.points) {
    const Eigen::Vector3d q = s.truth * p;
    s.normalized.emplace_back(q.x() / q.z() + gauss(random), q.y() / q.z() + gauss(random));
  }
  return s;
}

std::vector<RigidTransform> opencv_ippe(const Scene& s) {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    object.emplace_back(s.points[i].x(), s.points[i].y(), s.points[i].z());
    image.emplace_back(s.normalized[i].x(), s.normalized[i].y());
  }
  std::vector<cv::Mat> rvecs, tvecs;
  cv::solvePnPGeneric(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvecs, tvecs, false,
                      cv::SOLVEPNP_IPPE);
  std::vector<RigidTransform> poses;
  for (std::size_t i = 0; i < rvecs.size(); ++i) {
    cv::Mat rotation_cv;
    cv::Rodrigues(rvecs[i], rotation_cv);
    Eigen::Matrix3d rotation;
    cv::cv2eigen(rotation_cv, rotation);
    poses.emplace_back(rotation, Eigen::Vector3d(tvecs[i].at<double>(0), tvecs[i].at<double>(1),
                                                 tvecs[i].at<double>(2)));
  }
  return poses;
}

double distance(const RigidTransform& a, const RigidTransform& b) {
  return rotation_angle_between(a.rotation(), b.rotation()) +
         (a.translation() - b.translation()).norm();
}

TEST(Ippe, NoiseFreeImagesGiveTheTruePoseExactly) {
  std::mt19937_64 random(3);
  for (int trial = 0; trial < 200; ++trial) {
    const Scene s = random_scene(random, 4 + trial % 5, 0.0);
    const auto both = ippe(s.points, s.normalized);
    ASSERT_TRUE(both) << "trial " << trial;
    const double error = std::min(distance((*both)[0], s.truth), distance((*both)[1], s.truth));
    EXPECT_LT(error, 1e-7) << "trial " << trial;
  }
}

double rms(const RigidTransform& pose, const Scene& s) {
  double sum = 0.0;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    const Eigen::Vector3d q = pose * s.points[i];
    sum += (q.head<2>() / q.z() - s.normalized[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(s.points.size()));
}

TEST(Ippe, GivesTheTwoPosesOpenCvGives) {
  std::mt19937_64 random(4);
  for (int trial = 0; trial < 200; ++trial) {
    const Scene s = random_scene(random, 4 + trial % 5, 0.0);
    const auto ours = ippe(s.points, s.normalized);
    const std::vector<RigidTransform> theirs = opencv_ippe(s);
    ASSERT_TRUE(ours);
    ASSERT_EQ(theirs.size(), 2u);
    for (const RigidTransform& pose : *ours) {
      const double nearest = std::min(distance(pose, theirs[0]), distance(pose, theirs[1]));
      EXPECT_LT(nearest, 1e-5) << "trial " << trial;
    }
    EXPECT_GT(distance((*ours)[0], (*ours)[1]), 1e-6) << "two distinct poses, trial " << trial;
  }
}

TEST(Ippe, FitsNoisyImagesAsWellAsOpenCv) {
  // With noise the two homography estimators differ; the better pose of each fits about as well.
  std::mt19937_64 random(5);
  std::vector<double> ratios;
  for (int trial = 0; trial < 200; ++trial) {
    const Scene s = random_scene(random, 4 + trial % 5, 0.002);
    const auto ours = ippe(s.points, s.normalized);
    const std::vector<RigidTransform> theirs = opencv_ippe(s);
    ASSERT_TRUE(ours);
    ASSERT_EQ(theirs.size(), 2u);
    const double our_best = std::min(rms((*ours)[0], s), rms((*ours)[1], s));
    const double their_best = std::min(rms(theirs[0], s), rms(theirs[1], s));
    EXPECT_LT(our_best, 2.0 * their_best + 1e-4) << "trial " << trial;
    ratios.push_back(our_best / their_best);
  }
  std::nth_element(ratios.begin(), ratios.begin() + 100, ratios.end());
  EXPECT_LT(ratios[100], 1.1);  // the median
}

TEST(Ippe, DegenerateLayoutsGiveNothing) {
  std::vector<Eigen::Vector3d> line;
  std::vector<Eigen::Vector2d> image;
  for (int i = 0; i < 5; ++i) {
    line.emplace_back(0.1 * i, 0.0, 0.0);
    image.emplace_back(0.01 * i, 0.02);
  }
  EXPECT_FALSE(ippe(line, image));
  EXPECT_FALSE(ippe(std::span(line).first(3), std::span(image).first(3)));  // too few
  EXPECT_FALSE(ippe(line, std::span(image).first(4)));                      // sizes differ
}

}  // namespace
}  // namespace evmocap::pose
