#pragma once

/// @file
/// @brief Timed poses and trajectories (what TUM files hold).

#include <evmocap/core/rigid_transform.hpp>
#include <optional>
#include <vector>

namespace evmocap {

/// @brief A pose at a time. The pose maps body coordinates into the reference frame.
struct StampedPose {
  double t_s{0.0};
  RigidTransform pose;
};

/// @brief Poses in strictly increasing time, interpolated between samples.
class Trajectory {
 public:
  Trajectory() = default;
  /// @throws ConfigError when the times are not strictly increasing or not finite.
  explicit Trajectory(std::vector<StampedPose> samples);

  [[nodiscard]] const std::vector<StampedPose>& samples() const { return samples_; }
  [[nodiscard]] bool empty() const { return samples_.empty(); }
  [[nodiscard]] std::size_t size() const { return samples_.size(); }
  [[nodiscard]] double t_first_s() const { return samples_.front().t_s; }
  [[nodiscard]] double t_last_s() const { return samples_.back().t_s; }

  /// @return the pose at t_s (translation linear, rotation slerp), or nullopt outside the
  /// covered time range.
  [[nodiscard]] std::optional<RigidTransform> at(double t_s) const;

 private:
  std::vector<StampedPose> samples_;
};

}  // namespace evmocap
