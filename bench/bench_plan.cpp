// The planner's step, replayed: a 6-drone (a 20-drone, a marker-less 6-drone) crossing is flown
// once on the fleet's quadrotor model, every planning problem on the way is kept (the planner's
// state, the drone's estimate, its neighbours' predictions), and the benchmark solves them again.
// The counters give the per-step p50 / p99 over one pass of them all.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <evmocap/fleet/quadrotor.hpp>
#include <evmocap/plan/planner.hpp>
#include <vector>

namespace {

using Eigen::Vector3d;
using evmocap::plan::DroneEstimate;
using evmocap::plan::Prediction;
using evmocap::plan::RecedingHorizonPlanner;

struct Snapshot {
  RecedingHorizonPlanner planner;
  DroneEstimate estimate;
  std::vector<Prediction> neighbours;
};

/// Drones on a circle fly across it through the middle; returns every planning step's problem.
std::vector<Snapshot> record_crossing(int drones, double radius_m, double horizontal_m) {
  evmocap::plan::PlannerConfig config;
  config.horizontal_clearance_m = horizontal_m;
  config.speed_limit_mps = 0.8;
  config.cruise_speed_mps = 0.6;
  config.d_safe_m = 0.3;
  config.max_solve_ms = 1e6;  // the evaluation limit only, as `evmocap fly` in simulated time
  std::vector<evmocap::fleet::Quadrotor> fleet;
  std::vector<RecedingHorizonPlanner> planners;
  for (int i = 0; i < drones; ++i) {
    const double a = 2.0 * M_PI * i / drones;
    const Vector3d d(std::cos(a), std::sin(a), 0.0);
    const Vector3d start = radius_m * d + Vector3d(0, 0, 0.8 + 0.05 * (i % 3));
    const Vector3d goal = -radius_m * d + Vector3d(0, 0, 0.8 + 0.05 * (i % 3));
    evmocap::fleet::QuadrotorConfig model;
    model.takeoff_height_m = start.z();
    model.takeoff_spin_up_s = 0.0;
    fleet.emplace_back(model, Vector3d(start.x(), start.y(), 0.0), 0.0,
                       100u + static_cast<unsigned>(i));
    fleet.back().takeoff();
    while (fleet.back().state().mode != evmocap::fleet::FlightMode::kFlying)
      fleet.back().step(0.01);
    config.priority = i;
    planners.emplace_back(i, evmocap::plan::Corridor({start, goal}, 0.3), config);
  }
  std::vector<Snapshot> snapshots;
  std::vector<Prediction> shared(static_cast<std::size_t>(drones));
  double t = 0.0;
  for (int step = 0; step < 200; ++step) {
    std::vector<Prediction> next = shared;
    for (std::size_t i = 0; i < fleet.size(); ++i) {
      const auto& s = fleet[i].state();
      const DroneEstimate estimate{t, s.position_m, s.velocity_mps, 0.005, Vector3d::Zero()};
      snapshots.push_back({planners[i], estimate, shared});
      const auto result = planners[i].plan(estimate, shared);
      next[i] = result.prediction;
      evmocap::fleet::VelocityCommand command;
      command.body_velocity_mps = result.velocity_command_mps;  // yaw 0: body = world
      fleet[i].command(command);
    }
    shared = next;
    for (int k = 0; k < 50; ++k) {
      for (auto& drone : fleet) drone.step(0.002);
      t += 0.002;
    }
  }
  return snapshots;
}

void run(benchmark::State& state, int drones, double radius_m, double horizontal_m = 0.0) {
  static std::vector<std::vector<Snapshot>> recorded(64);
  auto& snapshots = recorded[static_cast<std::size_t>(drones + (horizontal_m > 0.0 ? 32 : 0))];
  if (snapshots.empty()) snapshots = record_crossing(drones, radius_m, horizontal_m);
  std::size_t next = 0;
  for (auto _ : state) {
    Snapshot copy = snapshots[next];
    benchmark::DoNotOptimize(copy.planner.plan(copy.estimate, copy.neighbours));
    next = (next + 1) % snapshots.size();
  }
  std::vector<double> ms;
  for (const Snapshot& s : snapshots) {
    Snapshot copy = s;
    const auto begin = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(copy.planner.plan(copy.estimate, copy.neighbours));
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin)
                     .count());
  }
  std::sort(ms.begin(), ms.end());
  state.counters["p50_ms"] = ms[ms.size() / 2];
  state.counters["p99_ms"] = ms[ms.size() * 99 / 100];
  state.counters["steps"] = static_cast<double>(ms.size());
}

void BM_Planner_SixCrossing(benchmark::State& state) {
  run(state, 6, 1.0);
}
void BM_Planner_TwentyCrossing(benchmark::State& state) {
  run(state, 20, 2.5);
}
// Marker-less: each neighbour also kept three radii apart in the horizontal plane (twice the
// separation constraints).
void BM_Planner_SixCrossingMarkerless(benchmark::State& state) {
  run(state, 6, 1.0, 3.0 * 0.088);
}

BENCHMARK(BM_Planner_SixCrossing)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Planner_TwentyCrossing)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Planner_SixCrossingMarkerless)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
