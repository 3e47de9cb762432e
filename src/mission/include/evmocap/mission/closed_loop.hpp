#pragma once

/// @file
/// @brief The closed loop of a mission: simulated drones behind emulated Tellos on loopback UDP,
/// the event camera watching them, the chosen mocap (the simulator's truth, the LED markers, or
/// marker-less detection and tracking), one receding-horizon planner per drone, and rc commands
/// back over the Tello links. Simulated time by default (the loop waits for each stage, so a run
/// repeats); real time paces it by the wall clock.

#include <chrono>
#include <cstdint>
#include <evmocap/core/trajectory.hpp>
#include <evmocap/eval/mission_eval.hpp>
#include <evmocap/mission/mission.hpp>
#include <evmocap/plan/path.hpp>
#include <evmocap/plan/response_identifier.hpp>
#include <functional>
#include <string>
#include <vector>

namespace evmocap::mission {

struct FlightOptions {
  bool real_time{false};
  /// The emulated drones listen on <prefix><10 + index>, one loopback address each, the way
  /// Tellos in station mode have one address each.
  std::string loopback_prefix{"127.0.0."};
  double truth_rate_hz{100.0};  ///< samples of the true poses (files and figures)
  std::function<void(double fraction)> progress;
};

struct DroneFlight {
  std::string name;
  plan::Corridor corridor;
  std::vector<StampedPose> truth;     ///< world_from_body
  std::vector<StampedPose> estimate;  ///< what the mocap reported, world frame
  std::vector<double> replan_ms;
  std::uint64_t infeasible_steps{0};
  std::uint64_t yields{0};  ///< times it backed away, stalled, for a drone of higher priority
  /// The delay and response it was last planned with (identified in flight, or the mission's).
  plan::ResponseModel response;
  std::vector<double> mocap_error_m;  ///< per reported pose: distance to the true position
  double airborne_s{-1.0};            ///< when it reached its first waypoint's start
  double landed_s{-1.0};
};

struct SentCommand {
  double t_s;
  std::size_t drone;
  double vx_mps, vy_mps, vz_mps;  ///< body frame: forward, left, up (as the rc sticks say)
  double yaw_rate_radps;          ///< counter-clockwise
  std::string rc;                 ///< the datagram
};

struct FlightNote {
  double t_s;
  std::string drone;
  std::string what;
};

struct FlightResult {
  std::vector<DroneFlight> drones;
  std::vector<SentCommand> commands;
  eval::MissionFigures figures;
  std::vector<std::pair<double, double>> separation;  ///< time, smallest pair distance
  double t_mission_s{0.0};  ///< from the first drone's start on its waypoints to the last landing
  double duration_s{0.0};   ///< simulated
  bool completed{false};    ///< every drone landed in time
  /// Wall clock, from the mocap handing its newest fix over to the rc datagram leaving.
  std::vector<double> mocap_to_command_ms;
  std::vector<double> pose_age_ms;  ///< simulated: the newest pose's age at each command
  std::uint64_t infeasible_steps{0};
  std::uint64_t yields{0};
  std::uint64_t events{0};  ///< camera events (markers, marker-less)
  std::uint64_t mocap_poses{0};
  std::vector<FlightNote> notes;  ///< faults seen and what was done
  double wall_s{0.0};
};

/// @brief Flies the mission. @throws ConfigError for an impossible mission, IoError when a
/// loopback address cannot be bound.
[[nodiscard]] FlightResult fly_mission(const Mission& mission, const FlightOptions& options = {});

}  // namespace evmocap::mission
