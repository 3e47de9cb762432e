#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/plan/path.hpp>

namespace evmocap::plan {
namespace {

using Eigen::Vector3d;

TEST(Path, ASquareStartsAtTheCornerNearestAndCloses) {
  const auto points = shape_waypoints(PathShape::kSquare, {0, 0, 1}, 2.0, {0.9, 1.2, 0});
  ASSERT_EQ(points.size(), 5u);
  EXPECT_TRUE(points.front().isApprox(Vector3d(1, 1, 1)));
  EXPECT_TRUE(points.back().isApprox(points.front()));
  const Corridor corridor(points, 0.2);
  EXPECT_NEAR(corridor.length_m(), 8.0, 1e-9);
}

TEST(Path, ACircleHasItsDiameter) {
  const auto points = shape_waypoints(PathShape::kCircle, {1, 0, 1}, 2.0, {0, 0, 0});
  ASSERT_EQ(points.size(), 17u);
  for (const Vector3d& p : points) EXPECT_NEAR((p - Vector3d(1, 0, 1)).norm(), 1.0, 1e-9);
  EXPECT_NEAR(points.front().x(), 0.0, 1e-9);  // nearest the start
}

TEST(Path, ALawnmowerCoversItsLanesFromTheNearestEnd) {
  const auto points = shape_waypoints(PathShape::kLawnmower, {0, 0, 1}, 2.0, {1.5, 1.5, 0}, 3);
  ASSERT_EQ(points.size(), 6u);
  EXPECT_NEAR((points.front() - Vector3d(1, 1, 1)).norm(), 0.0, 1e-9);
}

TEST(Path, ASplinePassesThroughItsKnotsSmoothly) {
  const std::vector<Vector3d> knots{{0, 0, 1}, {1, 1, 1}, {2, 0, 1}, {3, 1, 1}};
  const auto samples = sample_spline(knots, 0.05);
  EXPECT_TRUE(samples.front().isApprox(knots.front()));
  EXPECT_TRUE(samples.back().isApprox(knots.back()));
  const Corridor corridor(samples, 0.1);
  for (const Vector3d& knot : knots) EXPECT_LT(corridor.nearest(knot).distance_m, 1e-9);
  // No kinks: consecutive directions turn by a few degrees at most.
  for (std::size_t i = 2; i < samples.size(); ++i) {
    const Vector3d a = (samples[i - 1] - samples[i - 2]).normalized();
    const Vector3d b = (samples[i] - samples[i - 1]).normalized();
    EXPECT_GT(a.dot(b), std::cos(12.0 * M_PI / 180.0)) << i;
  }
}

TEST(Path, TheCorridorContainsWhatIsWithinItsHalfWidth) {
  const Corridor corridor({{0, 0, 1}, {2, 0, 1}, {2, 2, 1}}, 0.3);
  EXPECT_TRUE(corridor.contains({1.0, 0.29, 1.0}));
  EXPECT_FALSE(corridor.contains({1.0, 0.31, 1.0}));
  EXPECT_TRUE(corridor.contains({1.0, 0.0, 1.25}));
  EXPECT_TRUE(corridor.contains({2.2, 1.0, 1.0}));
  EXPECT_FALSE(corridor.contains({1.0, 1.0, 1.0}));
  const PathPoint near = corridor.nearest({2.1, 1.5, 1.0});
  EXPECT_EQ(near.segment, 1u);
  EXPECT_NEAR(near.arc_m, 3.5, 1e-9);
  EXPECT_TRUE(corridor.point_at(3.0).isApprox(Vector3d(2, 1, 1)));
  EXPECT_TRUE(corridor.point_at(99.0).isApprox(Vector3d(2, 2, 1)));
}

TEST(Path, BadPathsNameTheirKey) {
  EXPECT_THROW(Corridor({{0, 0, 0}, {0, 0, 0}}, 0.3), ConfigError);
  EXPECT_THROW(Corridor({{0, 0, 0}, {1, 0, 0}}, 0.0), ConfigError);
  EXPECT_THROW((void)path_shape("triangle"), ConfigError);
  EXPECT_THROW((void)shape_waypoints(PathShape::kSquare, {0, 0, 1}, -1.0, {0, 0, 0}), ConfigError);
}

}  // namespace
}  // namespace evmocap::plan
