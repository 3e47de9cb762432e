#pragma once

/// @file
/// @brief A drone's position and velocity for its planner, from the mocap's positions and the
/// commands sent: a Kalman filter whose prediction is the fleet's model (a first-order velocity
/// response to the command in force). Without mocap updates (a lost track) it flies on the
/// commands, and its growing sigma widens every margin the planners keep from it.

#include <Eigen/Core>

namespace evmocap::plan {

struct StateEstimatorConfig {
  double response_time_s{0.25};
  double acceleration_noise_mps2{1.0};  ///< what the model misses: wind, gusts, rc steps
  double initial_sigma_m{0.05};
};

class StateEstimator {
 public:
  StateEstimator(const Eigen::Vector3d& position_m, double t_s, StateEstimatorConfig config = {});

  /// @brief Advances to `t_s` with `command_mps` (world frame) in force.
  void predict(double t_s, const Eigen::Vector3d& command_mps);
  /// @brief A mocap position at the current time, with its sigma per axis.
  void update(const Eigen::Vector3d& position_m, double sigma_m);
  /// @brief Snaps to a position (and a velocity) known exactly, e.g. on the ground before takeoff.
  void reset(const Eigen::Vector3d& position_m, const Eigen::Vector3d& velocity_mps);

  [[nodiscard]] double t_s() const { return t_s_; }
  [[nodiscard]] const Eigen::Vector3d& position_m() const { return position_m_; }
  [[nodiscard]] const Eigen::Vector3d& velocity_mps() const { return velocity_mps_; }
  /// @return the position's standard deviation (per axis, the same on every axis).
  [[nodiscard]] double position_sigma_m() const;
  /// @return the Mahalanobis distance of a measurement, squared (per-axis chi-square, 3 dof).
  [[nodiscard]] double mahalanobis2(const Eigen::Vector3d& position_m, double sigma_m) const;

 private:
  StateEstimatorConfig config_;
  double t_s_;
  Eigen::Vector3d position_m_;
  Eigen::Vector3d velocity_mps_{Eigen::Vector3d::Zero()};
  Eigen::Matrix2d covariance_;  // [position, velocity] of one axis; the axes are alike
};

}  // namespace evmocap::plan
