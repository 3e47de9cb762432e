#pragma once

/// @file
/// @brief A body's pose from its LEDs' image positions in one camera: IPPE for coplanar LED
/// layouts (both of its solutions, the ambiguous one chosen by continuity with the previous
/// pose), SQPnP otherwise, three LEDs from the previous pose, then a Levenberg-Marquardt
/// refinement, all on pixels undistorted by the camera model.

#include <cstdint>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/marker_model.hpp>
#include <evmocap/core/rigid_transform.hpp>
#include <optional>
#include <span>
#include <vector>

namespace evmocap::pose {

/// @brief A pose and how good it is.
struct PoseEstimate {
  std::int64_t t_us{0};  ///< time of the newest event behind it
  std::size_t body{0};
  RigidTransform camera_from_body{};
  int markers_used{0};
  double reprojection_rms_px{0.0};
  /// 6x6 covariance of [the body's position in the camera frame (m), its rotation about the
  /// camera's axes (rad)]; zero when unknown (a PnP solution alone).
  Eigen::Matrix<double, 6, 6> covariance{Eigen::Matrix<double, 6, 6>::Zero()};
  int hypotheses{1};  ///< poses still explaining the LEDs (two while a mirror is undecided)
};

struct PnpConfig {
  double max_reprojection_px{2.0};  ///< worse fits are refused
  /// A fit of five or more LEDs worse than this (or refused) is solved again without each LED
  /// in turn; infinity: never.
  double outlier_rms_px{1.0};
  /// Above this angle to the previous pose, a three-LED solution is refused.
  double max_rotation_step_deg{45.0};
};

/// @brief How far an observation lies in the image from where `camera_from_body` puts its LED
/// (through the camera's distortion), pixels; infinity for an LED the body does not have or one
/// behind the camera.
[[nodiscard]] double reprojection_distance_px(const CameraModel& camera, const MarkerBody& body,
                                              const RigidTransform& camera_from_body,
                                              const MarkerObservation& observation);

/// @brief Solves poses body by body, remembering each body's last pose for continuity.
class PnpSolver {
 public:
  /// @throws ConfigError when a body has fewer than three markers.
  PnpSolver(CameraModel camera, MarkerModel model, PnpConfig config = {});

  /// @brief The pose of `body` from observations of its markers (one time; unknown marker ids
  /// are ignored). @return nullopt when there are too few, the fit is poor or ambiguous.
  std::optional<PoseEstimate> solve(std::size_t body,
                                    std::span<const MarkerObservation> observations);

  /// @brief Every pose that fits the observations within the acceptance (a coplanar layout
  /// seen from afar has two: a pose and its mirror about the line of sight; a three-LED layout
  /// SQPnP's), best fit first, without tracking from the previous pose.
  std::vector<PoseEstimate> solutions(std::size_t body,
                                      std::span<const MarkerObservation> observations);

  /// @brief Forgets a body's previous pose (e.g. after a long gap).
  void reset(std::size_t body) { previous_.at(body).reset(); }
  [[nodiscard]] const MarkerModel& model() const { return model_; }

 private:
  struct Correspondences;
  [[nodiscard]] Correspondences gather(std::size_t body,
                                       std::span<const MarkerObservation> observations) const;
  [[nodiscard]] double rms_px(const RigidTransform& pose, const Correspondences& c) const;
  /// The fits of all_solutions, or of all LEDs but one where that fits clearly better.
  std::vector<PoseEstimate> global_solutions(std::size_t body, const Correspondences& c,
                                             const std::optional<RigidTransform>& seed);
  /// Every fit of all the correspondences, refined and best first.
  std::vector<PoseEstimate> all_solutions(std::size_t body, const Correspondences& c,
                                          const std::optional<RigidTransform>& seed);

  CameraModel camera_;
  MarkerModel model_;
  PnpConfig config_;
  std::vector<bool> coplanar_;
  std::vector<std::optional<RigidTransform>> previous_;
};

}  // namespace evmocap::pose
