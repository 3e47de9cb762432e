#include <gtest/gtest.h>

#include <evmocap/eval/mission_eval.hpp>

namespace evmocap::eval {
namespace {

using Eigen::Vector3d;

TEST(MissionMonitor, CountsViolationsCollisionsAndCorridorExits) {
  std::vector<plan::Corridor> corridors{plan::Corridor({{0, 0, 1}, {2, 0, 1}}, 0.1),
                                        plan::Corridor({{0, 1, 1}, {2, 1, 1}}, 0.1)};
  MissionMonitor monitor(0.3, 0.15, corridors);
  const std::vector<MissionPhase> flying(2, MissionPhase::kWaypoints);
  monitor.add(0.0, {{0, 0, 1}, {0, 1, 1}}, flying);
  monitor.add(0.1, {{1, 0.05, 1}, {1, 0.3, 1}}, flying);   // 0.25 apart: d_safe; second out
  monitor.add(0.2, {{1, 0.05, 1}, {1, 0.15, 1}}, flying);  // 0.10: contact
  monitor.add(0.3, {{1, 0.05, 1}, {1, 0.16, 1}}, flying);  // still in contact: one collision
  monitor.add(0.4, {{1, 0.0, 1}, {1, 1.0, 1}}, {MissionPhase::kWaypoints, MissionPhase::kLanding});
  const MissionFigures& f = monitor.figures();
  EXPECT_EQ(f.samples, 5u);
  EXPECT_NEAR(f.min_separation_m, 0.10, 1e-9);
  EXPECT_EQ(f.d_safe_violations, 3u);
  EXPECT_EQ(f.collisions, 1u);
  EXPECT_EQ(f.corridor_samples, 9u);
  EXPECT_EQ(f.out_of_corridor, 3u);
  EXPECT_NEAR(f.boundary_violation_rate(), 3.0 / 9.0, 1e-12);
  ASSERT_EQ(monitor.separation().size(), 5u);
  EXPECT_NEAR(monitor.separation()[1].second, 0.25, 1e-9);
}

}  // namespace
}  // namespace evmocap::eval
