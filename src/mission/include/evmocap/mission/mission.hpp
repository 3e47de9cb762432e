#pragma once

/// @file
/// @brief A mission (`evmocap fly MISSION.yaml`): the drones, their paths, the separation and
/// corridor they must keep, the mocap that tells the planners where they are, the camera, and
/// faults to inject. Every key is checked; a bad file is one ConfigError naming the key.

#include <Eigen/Core>
#include <cstdint>
#include <evmocap/fleet/quadrotor.hpp>
#include <evmocap/sim/scenario.hpp>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace evmocap::mission {

enum class MocapKind { kTruth, kMarkers, kMarkerless };

struct MissionDrone {
  std::string name;
  Eigen::Vector3d start_m{Eigen::Vector3d::Zero()};  ///< on the ground
  double yaw_rad{0.0};
  /// Waypoints after takeoff, in order; it lands below the last.
  std::vector<Eigen::Vector3d> waypoints_m;
  std::string path;  ///< the shape they came from, or "waypoints"
  int priority{0};
  std::vector<sim::LedConfig> leds;  ///< empty: the default layout of its index (markers)
};

enum class FaultKind { kMocapLoss, kLinkLoss, kWind };

struct Fault {
  FaultKind kind{FaultKind::kMocapLoss};
  std::size_t drone{0};
  double at_s{0.0};
  double duration_s{0.0};  ///< 0: to the end
  Eigen::Vector3d wind_mps{Eigen::Vector3d::Zero()};
  double gust_sigma_mps{0.0};
};

struct MissionPlanner {
  double step_s{0.1};
  int horizon_steps{12};
  double cruise_fraction{0.75};  ///< cruise speed as a share of the speed limit
  double margin_m{0.02};
  double max_solve_ms{4.0};
  /// Identify each drone's delay and response in flight and plan with what it does.
  bool identify_response{true};
};

struct Mission {
  std::string name{"mission"};
  std::uint64_t seed{1};
  double d_safe_m{0.3};
  double corridor_half_width_m{0.3};
  double max_speed_mps{1.0};  ///< the planners keep to 80 % of it
  MocapKind mocap{MocapKind::kTruth};
  std::string detector{"rotor"};  ///< marker-less: rotor or cnn
  std::string model;              ///< marker-less CNN model file (empty: the shipped one)
  sim::SensorConfig camera;       ///< default: the paper's ceiling VGA
  double max_duration_s{120.0};
  double takeoff_height_m{0.8};
  double landing_approach_m{0.3};  ///< planned descent to this height, then the Tello lands
  double drone_radius_m{0.088};    ///< centre to propeller tip: two closer than twice this collide
  /// The drones as they fly. The planners assume the first-order model with its response time
  /// and command delay; `dynamics: tilt` and unmodelled_delay_s make them fly something else.
  fleet::QuadrotorConfig vehicle{};
  double unmodelled_delay_s{0.0};  ///< link latency the planners do not know of
  MissionPlanner planner{};
  std::vector<MissionDrone> drones;
  std::vector<Fault> faults;
};

[[nodiscard]] std::string to_string(MocapKind kind);

/// @brief Reads a mission file. @throws IoError, FormatError or ConfigError naming the key.
[[nodiscard]] Mission load_mission(const std::filesystem::path& path);
/// @brief Parses mission text; `file` names it in errors.
[[nodiscard]] Mission parse_mission(const std::string& text, const std::string& file,
                                    const std::filesystem::path& folder);

/// @return the paper's camera: a Prophesee Gen3 VGA on the ceiling, 2.8 m up, looking down.
[[nodiscard]] sim::SensorConfig ceiling_vga();

/// @return a Tello-class frame, as the arena scenarios draw it.
[[nodiscard]] sim::FrameConfig tello_frame();

/// @return the default LED layout of drone `index`: four LEDs on the motors, facing up, at
/// four frequencies of their own (700 Hz and up in 100 Hz steps, as the arena scenarios).
/// @throws ConfigError for an index beyond the distinct layouts (6 drones).
[[nodiscard]] std::vector<sim::LedConfig> default_leds(std::size_t index);

}  // namespace evmocap::mission
