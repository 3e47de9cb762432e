#include <gtest/gtest.h>

#include <evmocap/plan/state_estimator.hpp>

namespace evmocap::plan {
namespace {

using Eigen::Vector3d;

TEST(StateEstimator, FollowsPositionsAndLearnsTheVelocity) {
  StateEstimator estimator({0, 0, 1}, 0.0);
  const Vector3d velocity(0.5, -0.2, 0.0);
  for (int i = 1; i <= 100; ++i) {
    const double t = i * 0.01;
    estimator.predict(t, velocity);
    estimator.update(Vector3d(0, 0, 1) + velocity * t, 0.005);
  }
  EXPECT_NEAR((estimator.position_m() - Vector3d(0.5, -0.2, 1.0)).norm(), 0.0, 0.005);
  EXPECT_NEAR((estimator.velocity_mps() - velocity).norm(), 0.0, 0.05);
  EXPECT_LT(estimator.position_sigma_m(), 0.006);
}

TEST(StateEstimator, WithoutMocapItFliesOnTheCommandsAndGrowsUncertain) {
  StateEstimator estimator({0, 0, 1}, 0.0);
  for (int i = 1; i <= 100; ++i) {
    estimator.predict(i * 0.01, Vector3d::Zero());
    estimator.update({0, 0, 1}, 0.005);
  }
  const double settled = estimator.position_sigma_m();
  // Half a second without the mocap, commanded forward at 1 m/s (0.25 s response).
  for (int i = 1; i <= 50; ++i) estimator.predict(1.0 + i * 0.01, Vector3d(1, 0, 0));
  EXPECT_NEAR(estimator.position_m().x(), 0.5 - 0.25 * (1.0 - std::exp(-2.0)), 0.01);
  EXPECT_GT(estimator.position_sigma_m(), 3.0 * settled);
  EXPECT_GT(estimator.mahalanobis2({0.3, 0, 1}, 0.005), 0.0);
}

TEST(StateEstimator, LearnsAWindThatTheCommandsDoNotExplain) {
  StateEstimator estimator({0, 0, 1}, 0.0);
  const Vector3d command(0.4, 0.0, 0.0);
  const Vector3d wind(0.0, 0.3, 0.0);
  // The truth: the air velocity follows the command (0.25 s), the wind adds to it.
  Vector3d p(0, 0, 1), v = Vector3d::Zero();
  for (int i = 1; i <= 400; ++i) {
    const double dt = 0.01;
    v += (command - v) * (1.0 - std::exp(-dt / 0.25));
    p += (v + wind) * dt;
    estimator.predict(i * dt, command);
    estimator.update(p, 0.002);
  }
  EXPECT_NEAR((estimator.drift_mps() - wind).norm(), 0.0, 0.03);
  EXPECT_NEAR((estimator.velocity_mps() - (command + wind)).norm(), 0.0, 0.03);
}

TEST(StateEstimator, ADroneLostForLongIsSomewhereWithinTheCap) {
  StateEstimator estimator({0, 0, 1}, 0.0);
  for (int i = 1; i <= 1000; ++i) estimator.predict(i * 0.1, Vector3d::Zero());
  EXPECT_LE(estimator.position_sigma_m(), 1.0 + 1e-9);
  const double sigma = estimator.position_sigma_m();
  estimator.hold(200.0);
  EXPECT_DOUBLE_EQ(estimator.position_sigma_m(), sigma);
}

}  // namespace
}  // namespace evmocap::plan
