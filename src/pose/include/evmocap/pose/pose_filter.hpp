#pragma once

/// @file
/// @brief A constant-velocity filter on SE(3) that fuses LED observations directly: an
/// error-state Kalman filter whose state is the pose camera_from_body and its twist rate
/// (left perturbation), predicted with constant velocity and updated with each LED's
/// reprojection residual (undistorted, normalized coordinates); outlying LEDs are gated by
/// their Mahalanobis distance.

#include <Eigen/Core>
#include <cstdint>
#include <evmocap/core/rigid_transform.hpp>
#include <optional>
#include <utility>
#include <vector>

namespace evmocap::pose {

struct PoseFilterConfig {
  double observation_sigma{0.004};         ///< LED position noise, normalized units (px / f)
  double angular_acceleration_rad_s2{50};  ///< process noise (a flip peaks near 120 rad/s^2)
  double linear_acceleration_m_s2{10};
  double gate_chi2{16.0};           ///< per-LED gate on the 2-dof Mahalanobis distance
  double max_correction_rad{0.05};  ///< the most one LED's update may turn the pose
  /// When most of an update's LEDs (three or more) fail the gate, those that pass must lie
  /// within this many observation sigmas of the prediction, or none of them is fused.
  double outvoted_max_miss_sigmas{6.0};
};

/// @brief One LED seen: its body-frame position and its undistorted, normalized image position
/// (x / z, y / z), measured `age_s` before the filter's time (an LED slower than the window,
/// last seen a few milliseconds ago). The filter compares it with the pose it predicts for
/// that time by constant velocity.
struct FilterObservation {
  Eigen::Vector3d point_body;
  Eigen::Vector2d normalized;
  double age_s{0.0};
};

class PoseFilter {
 public:
  explicit PoseFilter(PoseFilterConfig config = {}) : config_(config) {}

  /// @brief Starts (or restarts) at a pose with zero velocity and a broad uncertainty.
  void reset(const RigidTransform& camera_from_body, double t_s);
  /// @brief Starts at a pose solved from `observations`, whose uncertainty adds to the broad
  /// default what they leave of it (their information at the pose, within a bound): four LEDs
  /// nearly in one plane, seen face on, hardly tell its tilt, and the LEDs that do (one off
  /// that plane, seen a window later) must then be free to correct it.
  void reset(const RigidTransform& camera_from_body, double t_s,
             const std::vector<FilterObservation>& observations);
  [[nodiscard]] bool initialised() const { return initialised_; }

  /// @brief Predicts to t_s, then updates with the observations; with `weigh_evidence`, also
  /// computes last_negative_log_likelihood().
  /// @return how many observations passed the gate.
  int update(double t_s, const std::vector<FilterObservation>& observations,
             bool weigh_evidence = false);
  /// @return whether observation i of the last update passed the gate.
  [[nodiscard]] bool accepted(std::size_t i) const { return accepted_[i] != 0; }

  [[nodiscard]] const RigidTransform& pose() const { return pose_; }
  /// @return the negative log-likelihood of the last update's observations under the
  /// filter's prediction (each LED's innovation against its covariance; a gated LED counts at
  /// the gate): the evidence that compares filters tracking rival hypotheses.
  [[nodiscard]] double last_negative_log_likelihood() const { return last_nll_; }
  [[nodiscard]] double time_s() const { return t_s_; }
  /// @return the 6x6 covariance of the pose ([translation, rotation] perturbation).
  [[nodiscard]] Eigen::Matrix<double, 6, 6> pose_covariance() const {
    return covariance_.topLeftCorner<6, 6>();
  }

 private:
  void predict(double t_s);

  PoseFilterConfig config_;
  bool initialised_{false};
  double t_s_{0.0};
  double last_nll_{0.0};
  RigidTransform pose_;
  Eigen::Matrix<double, 6, 1> velocity_{Eigen::Matrix<double, 6, 1>::Zero()};
  Eigen::Matrix<double, 12, 12> covariance_{Eigen::Matrix<double, 12, 12>::Identity()};
  std::vector<char> accepted_;
  std::vector<std::pair<double, std::size_t>>
      order_;  // of the last update's observations  // per observation of the last update
};

}  // namespace evmocap::pose
