#pragma once

/// @file
/// @brief Poses over a window of observations, not frame by frame: a smoother on SE(3) that
/// solves every pose of a stretch of observations at once (Ceres, sparse Cholesky), with a
/// motion prior between them (white jerk on the position, white angular acceleration on the
/// rotation) and, for a quadrotor, the physics that ties its tilt to its acceleration (its
/// thrust, along its thrust axis, plus gravity, is its acceleration: a 20 cm square 1.2 m away
/// shows its tilt barely in one image, but its path shows it well).
///
/// The LEDs' residuals take a robust loss; observations that the smoothed poses put far from
/// their LED are left out and the stretch is solved again. A value repeated exactly from the
/// row before (a tracker that lost its LED and kept its last value) is left out before; two
/// labels exchanged are recognised as a swap. Each pose's covariance comes from the stretch's
/// information (the exact marginal of the linearised chain), and a pose whose covariance says
/// the window cannot decide it, or whose LEDs would face away from the camera, is abstained
/// from. The gravity direction in the camera frame and the thrust axis in the body frame are
/// estimated with the poses.
///
/// The initial poses come from the forward filter (BodyTracker), which also decides between a
/// coplanar layout's mirror poses where the view does; the smoother's physics and look-ahead
/// then settle the stretches where the filter chose the wrong one.

#include <cstdint>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/marker_model.hpp>
#include <evmocap/pose/body_tracker.hpp>
#include <evmocap/pose/pnp.hpp>
#include <functional>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace evmocap::pose {

/// @brief What ties consecutive poses together.
enum class MotionPrior : std::uint8_t {
  kQuadrotor,  ///< smooth motion, and the tilt follows the acceleration (thrust along body z)
  kSmooth,     ///< smooth motion alone (a body that is not a quadrotor: a wand, a board)
};

/// @return "quadrotor" or "smooth".
[[nodiscard]] std::string_view to_string(MotionPrior prior);

struct PoseSmootherConfig {
  double pixel_sigma_px{1.0};  ///< an observation's noise (white and bias), pixels
  /// A tracker's slowly varying bias, per LED and axis, pixels (0: not modelled). Taken for
  /// white noise, it is averaged over thousands of rows into a tilt of its own; modelled (a
  /// Gauss-Markov process per LED, piecewise constant), the tilt rests on the physics. But in a
  /// hover the LEDs' mean tilt is all that tells gravity, so unset it is modelled (0.25 px)
  /// only where `gravity_camera` is given.
  std::optional<double> bias_sigma_px;
  double bias_correlation_s{1.5};  ///< the bias' correlation time
  double robust_px{2.0};           ///< residuals beyond this weigh less (Cauchy loss), pixels
  double reject_px{4.0};     ///< after a solve, observations this far off are left out, pixels
  double jerk_density{4.0};  ///< position's white jerk, m/s^3 per sqrt(Hz)
  double angular_acceleration_density{15.0};  ///< rotation's, rad/s^2 per sqrt(Hz)
  /// A quadrotor's about its z axis (its heading, which turns gently), rad/s^2 per sqrt(Hz).
  double yaw_acceleration_density{2.0};
  MotionPrior motion_prior{MotionPrior::kQuadrotor};
  double thrust_sigma_deg{4.0};  ///< how closely the thrust axis follows acceleration - gravity
  /// Which way gravity points in the camera frame, where the camera's mounting tells it (a
  /// level, the camera's IMU). A small square's tilt is barely seen in its image, and a slowly
  /// varying tracker bias of a few tenths of a pixel reads as a tilt of ten degrees or more;
  /// over a hover the physics ties the tilt to gravity alone. Unset, gravity is estimated with
  /// the poses (from the LEDs' mean tilt and the accelerations).
  std::optional<Eigen::Vector3d> gravity_camera;
  double gravity_sigma_deg{1.0};       ///< how well that direction is known
  double segment_gap_s{0.2};           ///< a pause this long between observations breaks the chain
  double knot_s{0.001};                ///< observations closer in time than this share one state
  double max_rotation_sigma_deg{8.0};  ///< a pose less certain than this is abstained from
  double max_position_sigma_m{0.08};
  bool detect_stale{true};  ///< leave out values repeated exactly from the row before
  int max_iterations{60};   ///< of each solve
  int threads{2};
  BodyTrackerConfig initial{};  ///< the forward filter that starts the smoother
  double initial_hold_s{0.01};  ///< the filter's hold (observations LED by LED)
};

/// @brief What became of one observation.
enum class ObservationVerdict : std::uint8_t {
  kUsed,     ///< fused
  kStale,    ///< the row before's value repeated exactly
  kSwapped,  ///< its label and another LED's exchanged
  kOutlier,  ///< too far from where the smoothed pose puts its LED (a jump, a reflection)
};

/// @return "used", "stale", "swapped" or "outlier".
[[nodiscard]] std::string_view to_string(ObservationVerdict verdict);

struct SmoothedBody {
  std::size_t times{0};      ///< observation times of the body
  std::size_t poses{0};      ///< poses given
  std::size_t abstained{0};  ///< times in a stretch without a pose the window can decide
  std::size_t stale{0};
  std::size_t swapped{0};
  std::size_t outliers{0};
  std::size_t stretches{0};                                    ///< chains solved (broken by pauses)
  Eigen::Vector3d gravity_camera{Eigen::Vector3d::Zero()};     ///< unit, the camera frame
  Eigen::Vector3d thrust_axis_body{Eigen::Vector3d::UnitZ()};  ///< unit, the body frame
  double rms_px{0.0};          ///< the used observations' RMS distance from the poses
  double pixel_sigma_px{0.0};  ///< the pixel noise the residuals showed, and the LEDs weighed by
  double bias_sigma_px{0.0};   ///< the tracker's bias modelled, per LED and axis (0: not)
  bool gravity_given{false};   ///< gravity_camera is the mounting's, not estimated
  /// The median over poses of their own LEDs' RMS distance from them: far above the pixel
  /// noise, the camera file does not fit the observations.
  double median_pose_rms_px{0.0};
  MotionPrior motion_prior{MotionPrior::kQuadrotor};
};

struct SmootherResult {
  std::vector<PoseEstimate> poses;           ///< every body's, in time order
  std::vector<ObservationVerdict> verdicts;  ///< per input observation
  std::vector<double> distances_px;          ///< per input observation, from its pose (or NaN)
  std::vector<SmoothedBody> bodies;
};

class PoseSmoother {
 public:
  /// @throws ConfigError on a bad setting or a body with fewer than three markers.
  PoseSmoother(CameraModel camera, MarkerModel model, PoseSmootherConfig config = {});

  /// @brief Smooths every body's poses from observations in time order (all bodies).
  /// @param progress called with the share done, 0 to 1, now and then.
  [[nodiscard]] SmootherResult smooth(std::span<const MarkerObservation> observations,
                                      const std::function<void(double)>& progress = {}) const;

 private:
  CameraModel camera_;
  MarkerModel model_;
  PoseSmootherConfig config_;
};

}  // namespace evmocap::pose
