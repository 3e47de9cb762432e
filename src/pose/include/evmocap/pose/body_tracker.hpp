#pragma once

/// @file
/// @brief Poses of every body of a marker model from marker observations: PnP to start (and to
/// restart after a loss), then the SE(3) constant-velocity filter fed with the LEDs directly,
/// so that a pose survives with three LEDs, or fewer for a few milliseconds.

#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/marker_model.hpp>
#include <evmocap/pose/pnp.hpp>
#include <evmocap/pose/pose_filter.hpp>
#include <optional>
#include <span>
#include <vector>

namespace evmocap::pose {

struct BodyTrackerConfig {
  PnpConfig pnp{};
  PoseFilterConfig filter{};
  double restart_after_s{0.02};  ///< without an accepted LED for this long, restart from PnP
  int min_markers{2};            ///< LEDs the filter needs in an update to report a pose
};

class BodyTracker {
 public:
  BodyTracker(CameraModel camera, MarkerModel model, BodyTrackerConfig config = {});

  /// @brief Updates `body` with the observations of one time (other bodies' are ignored).
  /// @return the body's pose at the observations' time, or nullopt.
  std::optional<PoseEstimate> update(std::size_t body,
                                     std::span<const MarkerObservation> observations);

 private:
  CameraModel camera_;
  MarkerModel model_;
  BodyTrackerConfig config_;
  PnpSolver pnp_;
  std::vector<PoseFilter> filters_;
  std::vector<double> last_accepted_s_;
  Eigen::Matrix3d k_inverse_;
};

}  // namespace evmocap::pose
