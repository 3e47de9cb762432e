// The planners fly the fleet's quadrotor model (not their own): delay, response, limits, drift.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/fleet/quadrotor.hpp>
#include <evmocap/plan/planner.hpp>

namespace evmocap::plan {
namespace {

using Eigen::Vector3d;

struct FlightFigures {
  double min_separation_m{std::numeric_limits<double>::infinity()};
  double max_speed_mps{0.0};
  double out_of_corridor{0.0};  // share of samples
  int infeasible{0};
  int yields{0};
  std::vector<double> finished_s;
  double p99_solve_ms{0.0};
};

FlightFigures fly(const std::vector<std::vector<Vector3d>>& paths, PlannerConfig config,
                  double corridor_half_width_m, double max_s, double drift_mps = 0.02) {
  std::vector<fleet::Quadrotor> drones;
  std::vector<RecedingHorizonPlanner> planners;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    fleet::QuadrotorConfig model;
    model.takeoff_height_m = paths[i].front().z();
    model.takeoff_spin_up_s = 0.0;
    model.response_time_s = config.response_time_s;
    model.command_delay_s = config.command_delay_s;
    model.wind.drift_sigma_mps = drift_mps;
    Vector3d ground = paths[i].front();
    ground.z() = 0.0;
    drones.emplace_back(model, ground, 0.3 * static_cast<double>(i), 10u + i);
    drones.back().takeoff();
    while (drones.back().state().mode != fleet::FlightMode::kFlying) drones.back().step(0.01);
    PlannerConfig mine = config;
    mine.priority = static_cast<int>(i);
    planners.emplace_back(static_cast<int>(i), Corridor(paths[i], corridor_half_width_m), mine);
  }
  FlightFigures figures;
  figures.finished_s.assign(paths.size(), -1.0);
  std::vector<Prediction> shared(paths.size());
  std::vector<double> solve_ms;
  std::size_t samples = 0, outside = 0;
  const double physics_s = 0.002;
  const int per_step = static_cast<int>(std::lround(config.step_s / physics_s));
  double t = 0.0;
  while (t < max_s) {
    std::vector<Prediction> next = shared;
    for (std::size_t i = 0; i < drones.size(); ++i) {
      if (figures.finished_s[i] >= 0.0) continue;
      const fleet::QuadrotorState& s = drones[i].state();
      DroneEstimate estimate{t, s.position_m, s.velocity_mps, 0.005};
      const PlanStep step = planners[i].plan(estimate, shared);
      solve_ms.push_back(step.solve_ms);
      figures.infeasible += step.feasible ? 0 : 1;
      figures.yields += step.started_yielding ? 1 : 0;
      next[i] = step.prediction;
      if (step.finished) figures.finished_s[i] = t;
      const double c = std::cos(s.yaw_rad), sn = std::sin(s.yaw_rad);
      const Vector3d& w = step.velocity_command_mps;
      fleet::VelocityCommand command;
      command.body_velocity_mps = {c * w.x() + sn * w.y(), -sn * w.x() + c * w.y(), w.z()};
      drones[i].command(command);
    }
    shared = next;
    for (int k = 0; k < per_step; ++k) {
      for (auto& drone : drones) drone.step(physics_s);
      t += physics_s;
      for (std::size_t i = 0; i < drones.size(); ++i) {
        const auto& a = drones[i].state();
        figures.max_speed_mps = std::max(figures.max_speed_mps, a.velocity_mps.norm());
        if (figures.finished_s[i] < 0.0) {
          ++samples;
          outside += planners[i].corridor().contains(a.position_m) ? 0u : 1u;
        }
        for (std::size_t j = i + 1; j < drones.size(); ++j)
          figures.min_separation_m = std::min(figures.min_separation_m,
                                              (a.position_m - drones[j].state().position_m).norm());
      }
    }
    if (std::all_of(figures.finished_s.begin(), figures.finished_s.end(),
                    [](double f) { return f >= 0.0; }))
      break;
  }
  figures.out_of_corridor =
      samples ? static_cast<double>(outside) / static_cast<double>(samples) : 0.0;
  std::sort(solve_ms.begin(), solve_ms.end());
  if (!solve_ms.empty()) figures.p99_solve_ms = solve_ms[solve_ms.size() * 99 / 100];
  return figures;
}

PlannerConfig slow_config() {
  PlannerConfig config;
  config.speed_limit_mps = 0.8;
  config.cruise_speed_mps = 0.6;
  config.d_safe_m = 0.3;
  config.max_solve_ms = 50.0;  // tests run under sanitizers too: the figure is the benchmark's
  return config;
}

TEST(Planner, OneDroneFliesItsSquareInsideTheCorridorAndFinishes) {
  const std::vector<Vector3d> square{{0, 0, 1}, {1.5, 0, 1}, {1.5, 1.5, 1}, {0, 1.5, 1}, {0, 0, 1}};
  const FlightFigures f = fly({square}, slow_config(), 0.25, 30.0);
  ASSERT_GE(f.finished_s[0], 0.0);
  EXPECT_LT(f.finished_s[0], 6.0 / 0.6 + 4.0);
  EXPECT_LE(f.max_speed_mps, 0.8 + 0.05);  // the limit, plus the drift
  EXPECT_LT(f.out_of_corridor, 0.01);
  EXPECT_EQ(f.infeasible, 0);
}

TEST(Planner, TwoDronesHeadOnPassEachOtherAtDSafe) {
  const std::vector<Vector3d> east{{-2, 0, 1}, {2, 0, 1}};
  const std::vector<Vector3d> west{{2, 0, 1}, {-2, 0, 1}};
  const FlightFigures f = fly({east, west}, slow_config(), 0.3, 30.0);
  EXPECT_GE(f.min_separation_m, 0.3);
  ASSERT_GE(f.finished_s[0], 0.0) << "deadlock";
  ASSERT_GE(f.finished_s[1], 0.0) << "deadlock";
  EXPECT_LT(std::max(f.finished_s[0], f.finished_s[1]), 15.0);
}

TEST(Planner, FourDronesCrossingAtOnePointKeepDSafe) {
  std::vector<std::vector<Vector3d>> paths;
  for (int i = 0; i < 4; ++i) {
    const double a = i * M_PI / 2.0;
    const Vector3d d(std::cos(a), std::sin(a), 0.0);
    paths.push_back({Vector3d(0, 0, 1) - 2.0 * d, Vector3d(0, 0, 1) + 2.0 * d});
  }
  const FlightFigures f = fly(paths, slow_config(), 0.3, 40.0);
  EXPECT_GE(f.min_separation_m, 0.3);
  for (int i = 0; i < 4; ++i) EXPECT_GE(f.finished_s[static_cast<std::size_t>(i)], 0.0) << i;
}

// Six drones through one point in corridors too narrow to pass in, kept apart as cylinders (the
// marker-less mocap's rule): decentralized planners block one another until the stalled ones
// back away for the drone of highest priority near them.
TEST(Planner, AStalledCrowdYieldsByPriorityAndEveryoneArrives) {
  std::vector<std::vector<Vector3d>> paths;
  for (int i = 0; i < 6; ++i) {
    // In from every 60 degrees, out between two of the ways in.
    const double in = i * M_PI / 3.0;
    const double out = in + M_PI + M_PI / 6.0;
    const Vector3d centre(0.0, 0.0, 0.9);
    paths.push_back({centre + 1.3 * Vector3d(std::cos(in), std::sin(in), 0.0), centre,
                     centre + 1.3 * Vector3d(std::cos(out), std::sin(out), 0.0)});
  }
  PlannerConfig config = slow_config();
  config.horizontal_clearance_m = 0.4;
  config.d_safe_m = 0.4;
  int arrived_without_yields = 0;
  for (const bool yield : {false, true}) {
    config.stall_s = yield ? 2.0 : 1e9;
    const FlightFigures f = fly(paths, config, 0.2, 60.0);
    int arrived = 0;
    for (const double at : f.finished_s) arrived += at >= 0.0 ? 1 : 0;
    EXPECT_GE(f.min_separation_m, config.d_safe_m) << "yield " << yield;
    if (!yield) {
      arrived_without_yields = arrived;
      continue;
    }
    EXPECT_EQ(arrived, 6) << "yields " << f.yields;
    EXPECT_GT(f.yields, 0);
    EXPECT_LT(*std::max_element(f.finished_s.begin(), f.finished_s.end()), 45.0);
  }
  // The crowd does block itself without the rule (else this test shows nothing).
  EXPECT_LT(arrived_without_yields, 6);
}

// A drone whose goal lies above another's takeoff spot, the other's way out through it, kept
// apart as cylinders: the drone of lower priority yields back to its path's start and can back no
// farther, so the one of higher priority, stalled short of its goal, yields to it in turn.
TEST(Planner, ADroneCorneredAtItsStartIsLetOut) {
  const std::vector<Vector3d> to_the_spot{{-1.0, 0.0, 0.9}, {1.0, 0.0, 0.9}, {1.0, 0.0, 0.3}};
  const std::vector<Vector3d> from_the_spot{{1.02, 0.0, 0.9}, {0.0, 0.0, 0.9}, {0.0, -1.2, 0.9}};
  PlannerConfig config = slow_config();
  config.horizontal_clearance_m = 0.264;
  const FlightFigures f = fly({to_the_spot, from_the_spot}, config, 0.12, 60.0);
  EXPECT_GE(f.min_separation_m, config.d_safe_m);
  EXPECT_GE(f.finished_s[0], 0.0) << "yields " << f.yields;
  EXPECT_GE(f.finished_s[1], 0.0) << "yields " << f.yields;  // without the rule: neither
  EXPECT_LT(std::max(f.finished_s[0], f.finished_s[1]), 45.0);
}

TEST(Planner, AStepWithNoFeasibleSolutionHoldsAndStepsAway) {
  const Corridor corridor({{0, 0, 1}, {3, 0, 1}}, 0.3);
  RecedingHorizonPlanner planner(1, corridor, slow_config());
  Prediction intruder;
  intruder.drone = 0;
  intruder.t_s = {0.0, 5.0};
  intruder.position_m = {Vector3d(0.1, 0, 1), Vector3d(0.1, 0, 1)};  // 10 cm away, staying
  const std::vector<Prediction> neighbours{intruder};
  const PlanStep step = planner.plan({0.0, {0, 0, 1}, Vector3d::Zero(), 0.005}, neighbours);
  EXPECT_FALSE(step.feasible);
  EXPECT_NE(step.status.find("infeasible"), std::string::npos);
  EXPECT_LT(step.velocity_command_mps.x(), -0.1);  // away from it
  EXPECT_EQ(step.neighbours_considered, 1);
}

TEST(Planner, UncertaintyWidensTheRoomKeptFromADrone) {
  const std::vector<Vector3d> east{{-2, 0, 1}, {2, 0, 1}};
  const Corridor corridor(east, 1.0);
  PlannerConfig config = slow_config();
  Prediction parked;
  parked.drone = 0;
  parked.t_s = {0.0, 5.0};
  parked.position_m = {Vector3d(0, 0.0, 1), Vector3d(0, 0.0, 1)};
  double passed_sure = 0.0, passed_unsure = 0.0;
  for (const double uncertainty : {0.0, 0.2}) {
    RecedingHorizonPlanner planner(1, corridor, config);
    parked.uncertainty_m = uncertainty;
    const std::vector<Prediction> neighbours{parked};
    // Put the drone beside the parked one and ask where it plans to be.
    const PlanStep step = planner.plan({0.0, {-1.0, 0, 1}, {0.6, 0, 0}, 0.005}, neighbours);
    EXPECT_TRUE(step.feasible) << step.status;
    double closest = 1e9;
    for (std::size_t j = 2; j < step.prediction.t_s.size(); ++j)
      closest = std::min(closest, (step.prediction.position_m[j] - parked.position_m[0]).norm());
    (uncertainty == 0.0 ? passed_sure : passed_unsure) = closest;
  }
  EXPECT_GE(passed_sure, 0.3 + 0.02 - 1e-3);
  EXPECT_GE(passed_unsure, 0.3 + 0.02 + 0.2 - 1e-3);
  EXPECT_LT(passed_sure, passed_unsure - 0.1);
}

TEST(Planner, ImpossibleSettingsNameTheKey) {
  const Corridor corridor({{0, 0, 1}, {1, 0, 1}}, 0.3);
  PlannerConfig config;
  config.horizon_steps = 1;
  try {
    RecedingHorizonPlanner planner(0, corridor, config);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "horizon_steps");
  }
  config = PlannerConfig{};
  config.yield_s = -1.0;
  try {
    RecedingHorizonPlanner planner(0, corridor, config);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "yield_s");
  }
}

}  // namespace
}  // namespace evmocap::plan
