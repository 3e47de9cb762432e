#pragma once

/// @file
/// @brief A drone's position, velocity and drift for its planner, from the mocap's positions and
/// the commands sent: a Kalman filter whose prediction is the fleet's model (the air velocity
/// follows the command in force with a first-order response) plus a slowly varying drift (wind:
/// what moves the drone beyond its commands), which the planner then flies against. Without
/// mocap updates (a lost track) it flies on the commands, and its growing sigma widens every
/// margin the planners keep from it.

#include <Eigen/Core>

namespace evmocap::plan {

struct StateEstimatorConfig {
  double response_time_s{0.25};
  double acceleration_noise_mps2{0.5};  ///< what the model misses: gusts, rc steps
  double drift_change_mps{0.2};         ///< how fast the drift may change, per sqrt(s)
  double initial_sigma_m{0.05};
  double max_sigma_m{1.0};  ///< a drone lost for long is somewhere within this
};

class StateEstimator {
 public:
  StateEstimator(const Eigen::Vector3d& position_m, double t_s, StateEstimatorConfig config = {});

  /// @brief Advances to `t_s` with `command_mps` (world frame) in force.
  void predict(double t_s, const Eigen::Vector3d& command_mps);
  /// @brief A measured velocity over the ground (a Tello's optical flow), sigma per axis.
  void update_velocity(const Eigen::Vector3d& velocity_mps, double sigma_mps);
  /// @brief Advances the clock without motion (a drone on the ground).
  void hold(double t_s);
  /// @brief The drone answers with another response time (identified in flight).
  void set_response_time(double response_time_s);
  /// @brief A mocap position at the current time, with its sigma per axis.
  void update(const Eigen::Vector3d& position_m, double sigma_m);

  [[nodiscard]] double t_s() const { return t_s_; }
  [[nodiscard]] Eigen::Vector3d position_m() const { return state_.row(0).transpose(); }
  /// @return the velocity the commands give (air velocity).
  [[nodiscard]] Eigen::Vector3d air_velocity_mps() const { return state_.row(1).transpose(); }
  /// @return the drift beyond the commands (wind).
  [[nodiscard]] Eigen::Vector3d drift_mps() const { return state_.row(2).transpose(); }
  /// @return the velocity over the ground: air velocity plus drift.
  [[nodiscard]] Eigen::Vector3d velocity_mps() const { return air_velocity_mps() + drift_mps(); }
  /// @return the position's standard deviation (per axis, the same on every axis).
  [[nodiscard]] double position_sigma_m() const;
  /// @return the Mahalanobis distance of a measurement, squared (3 degrees of freedom).
  [[nodiscard]] double mahalanobis2(const Eigen::Vector3d& position_m, double sigma_m) const;

 private:
  StateEstimatorConfig config_;
  double t_s_;
  Eigen::Matrix3d state_;       // rows: position, air velocity, drift; columns: x, y, z
  Eigen::Matrix3d covariance_;  // of one axis' [position, air velocity, drift]; the axes are alike
};

}  // namespace evmocap::plan
