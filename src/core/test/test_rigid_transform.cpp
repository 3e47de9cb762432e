#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/rigid_transform.hpp>
#include <random>

namespace evmocap {
namespace {

RigidTransform random_transform(std::mt19937_64& rng, double max_angle = 3.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Vector3d axis(u(rng), u(rng), u(rng));
  axis.normalize();
  const double angle = std::abs(u(rng)) * max_angle;
  return {so3_exp(axis * angle), Eigen::Vector3d(u(rng), u(rng), u(rng)) * 3.0};
}

TEST(RigidTransform, InverseComposesToIdentity) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 200; ++i) {
    const RigidTransform t = random_transform(rng);
    EXPECT_TRUE((t * t.inverse()).is_approx(RigidTransform{}, 1e-12, 1e-12));
    EXPECT_TRUE((t.inverse() * t).is_approx(RigidTransform{}, 1e-12, 1e-12));
  }
}

TEST(RigidTransform, CompositionMatchesMatrices) {
  std::mt19937_64 rng(2);
  for (int i = 0; i < 100; ++i) {
    const RigidTransform a = random_transform(rng), b = random_transform(rng);
    EXPECT_TRUE(((a * b).matrix() - a.matrix() * b.matrix()).isZero(1e-12));
    const Eigen::Vector3d p(0.3, -1.2, 2.0);
    EXPECT_TRUE(((a * b) * p - a * (b * p)).isZero(1e-12));
    EXPECT_TRUE(RigidTransform::from_matrix(a.matrix()).is_approx(a, 1e-12, 1e-12));
  }
}

TEST(RigidTransform, ExpOfLogIsIdentityMap) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 300; ++i) {
    const RigidTransform t = random_transform(rng, 3.14);
    EXPECT_TRUE(RigidTransform::exp(t.log()).is_approx(t, 1e-9, 1e-9));
  }
  // Near-identity uses the series expansion.
  const RigidTransform tiny(so3_exp(Eigen::Vector3d(1e-11, -2e-11, 0)),
                            Eigen::Vector3d(1e-3, 0, 0));
  EXPECT_TRUE(RigidTransform::exp(tiny.log()).is_approx(tiny, 1e-15, 1e-15));
}

TEST(RigidTransform, LogOfExpIsIdentityMap) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 300; ++i) {
    Eigen::Matrix<double, 6, 1> twist;
    for (int k = 0; k < 6; ++k) twist(k) = u(rng);
    EXPECT_TRUE((RigidTransform::exp(twist).log() - twist).isZero(1e-9));
  }
}

TEST(RigidTransform, So3ExpOfKnownRotation) {
  const Eigen::Quaterniond q = so3_exp(Eigen::Vector3d(0, 0, M_PI / 2));
  EXPECT_TRUE((q * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).isZero(1e-12));
  EXPECT_NEAR(so3_log(q).z(), M_PI / 2, 1e-12);
  EXPECT_NEAR(rotation_angle_between(Eigen::Quaterniond::Identity(), q), M_PI / 2, 1e-12);
}

TEST(RigidTransform, InterpolationEndpointsAndMidpoint) {
  const RigidTransform a(so3_exp(Eigen::Vector3d(0, 0, 0)), Eigen::Vector3d(0, 0, 0));
  const RigidTransform b(so3_exp(Eigen::Vector3d(0, 0, 1.0)), Eigen::Vector3d(2, 0, 0));
  EXPECT_TRUE(RigidTransform::interpolate(a, b, 0.0).is_approx(a));
  EXPECT_TRUE(RigidTransform::interpolate(a, b, 1.0).is_approx(b, 1e-12, 1e-12));
  const RigidTransform mid = RigidTransform::interpolate(a, b, 0.5);
  EXPECT_NEAR(so3_log(mid.rotation()).z(), 0.5, 1e-12);
  EXPECT_NEAR(mid.translation().x(), 1.0, 1e-12);
}

TEST(RigidTransform, OrthonormalizesRotationMatrices) {
  Eigen::Matrix3d r = so3_exp(Eigen::Vector3d(0.1, 0.2, 0.3)).toRotationMatrix();
  r(0, 0) += 1e-6;  // slightly off
  const RigidTransform t(r, Eigen::Vector3d::Zero());
  EXPECT_NEAR(t.rotation().norm(), 1.0, 1e-12);
  EXPECT_TRUE((t.rotation_matrix() * t.rotation_matrix().transpose() - Eigen::Matrix3d::Identity())
                  .isZero(1e-12));
}

}  // namespace
TEST(RigidTransform, ExpOfSmallTurnsBySeriesMatchesTheClosedForm) {
  // Below 0.01 rad exp() takes Taylor series: they agree with the closed form, and the two meet
  // without a step at the threshold.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const Eigen::Vector3d rho(u(rng), u(rng), u(rng));
    const double theta = i < 100 ? 0.0099 * std::abs(u(rng)) + 1e-6 : 0.01 * (1.0 + 1e-9);
    Eigen::Matrix<double, 6, 1> twist;
    twist << rho, theta * axis;
    const RigidTransform series = RigidTransform::exp(twist);
    // The closed form: V = I + (1 - cos) / theta^2 W + (theta - sin) / theta^3 W^2.
    const Eigen::Matrix3d w = skew(theta * axis);
    const Eigen::Matrix3d v = Eigen::Matrix3d::Identity() +
                              (1.0 - std::cos(theta)) / (theta * theta) * w +
                              (theta - std::sin(theta)) / (theta * theta * theta) * w * w;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(theta, axis));
    EXPECT_LT(rotation_angle_between(series.rotation(), q), 1e-13) << theta;
    EXPECT_LT((series.translation() - v * rho).norm(), 1e-11) << theta;
    if (i >= 100) {  // just above the threshold against just below it
      twist.tail<3>() = 0.01 * (1.0 - 1e-9) * axis;
      EXPECT_TRUE(RigidTransform::exp(twist).is_approx(series, 1e-10, 1e-10));
    }
  }
}

}  // namespace evmocap
