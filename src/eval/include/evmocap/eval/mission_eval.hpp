#pragma once

/// @file
/// @brief A flight's figures from the drones' true positions, sampled as it flies: the smallest
/// separation of any pair, the samples any pair is closer than d_safe, collisions (two closer
/// than twice the drone radius), and the paper's boundary violation rate O (the share of
/// samples a drone flying its waypoints is outside its corridor).

#include <Eigen/Core>
#include <cstdint>
#include <evmocap/plan/path.hpp>
#include <vector>

namespace evmocap::eval {

/// @brief Where a drone is in its mission.
enum class MissionPhase : std::uint8_t {
  kGround,     ///< before takeoff or after landing
  kTakeoff,    ///< climbing to its first waypoint's start
  kWaypoints,  ///< flying its path: O counts here
  kLanding,
};

struct MissionFigures {
  std::uint64_t samples{0};
  double min_separation_m{0.0};  ///< infinity with one drone
  std::uint64_t d_safe_violations{0};
  std::uint64_t collisions{0};  ///< pairs coming into contact (each contact once)
  std::uint64_t corridor_samples{0};
  std::uint64_t out_of_corridor{0};
  std::vector<std::uint64_t> corridor_samples_per_drone;
  std::vector<std::uint64_t> out_of_corridor_per_drone;
  [[nodiscard]] double boundary_violation_rate() const {
    return corridor_samples
               ? static_cast<double>(out_of_corridor) / static_cast<double>(corridor_samples)
               : 0.0;
  }
};

class MissionMonitor {
 public:
  MissionMonitor(double d_safe_m, double collision_distance_m,
                 std::vector<plan::Corridor> corridors);

  /// @brief One sample of every drone's true position and phase.
  void add(double t_s, const std::vector<Eigen::Vector3d>& positions_m,
           const std::vector<MissionPhase>& phases);

  [[nodiscard]] const MissionFigures& figures() const { return figures_; }
  /// @return per sample: time and the smallest separation of any pair then.
  [[nodiscard]] const std::vector<std::pair<double, double>>& separation() const {
    return separation_;
  }

 private:
  double d_safe_m_;
  double collision_distance_m_;
  std::vector<plan::Corridor> corridors_;
  MissionFigures figures_;
  std::vector<std::uint8_t> touching_;  // per pair
  std::vector<std::pair<double, double>> separation_;
};

}  // namespace evmocap::eval
