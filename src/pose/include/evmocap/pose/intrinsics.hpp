#pragma once

/// @file
/// @brief The focal length and principal point from the marker observations themselves: the
/// LED layout is a known calibration target, seen in many poses (a flip shows it at every
/// tilt), so an approximate calibration can be refined as a checkerboard's would be (Zhang's
/// method, OpenCV's calibrateCamera), with the lens distortion held as given.

#include <array>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/marker_model.hpp>
#include <span>
#include <string>

namespace evmocap::pose {

struct IntrinsicsRefinementConfig {
  int min_views{20};  ///< times with every LED of a body seen, at least
  int max_views{60};  ///< used at most, spread evenly (the solve is cubic in their number)
  double max_focal_change{0.35};     ///< a larger relative change is not believed
  double max_principal_shift{0.15};  ///< of the image size
  double min_rms_improvement{0.2};   ///< relative: a smaller gain keeps the given camera
};

struct IntrinsicsRefinement {
  CameraModel camera;  ///< refined when adopted, else the given one
  bool adopted{false};
  int views{0};               ///< times used
  double rms_before_px{0.0};  ///< reprojection RMS over those views with the given camera
  double rms_after_px{0.0};   ///< and with the refined one
  std::string reason;         ///< why not adopted (empty when adopted)
};

/// @brief Refines fx = fy and the principal point from observations (any order; grouped by
/// time and body). @return the given camera, with the reason, when there are too few full
/// views, the lens is fisheye, the fit does not improve enough or moves implausibly far.
IntrinsicsRefinement refine_intrinsics(const CameraModel& camera, const MarkerModel& model,
                                       std::span<const MarkerObservation> observations,
                                       IntrinsicsRefinementConfig config = {});

/// @brief What to calibrate, and from how many views.
struct CalibrationConfig {
  int min_views{10};  ///< times with every LED of the target seen, at least
  /// Used at most, spread evenly over the recording. OpenCV's calibrateCamera starts from 40
  /// of them (its dense solve grows with the cube of their number); a sparse bundle adjustment
  /// then refines the camera on all.
  int max_views{400};
  bool radial_k3{false};  ///< also fit k3 (wide lenses); else k1 and k2
  bool tangential{true};  ///< fit p1 and p2
  /// Hold fx and fy (a small target far away does not tell them from its distance).
  bool fix_focal_length{false};
  /// A view whose RMS error is beyond this many times the median (and 1 px) is a misread and
  /// is left out of a second solve.
  double outlier_view_ratio{3.0};
};

/// @brief A camera calibrated from an LED target's views, with each parameter's uncertainty.
struct Calibration {
  CameraModel camera;
  double rms_px{0.0};      ///< over the views used
  int views{0};            ///< used
  int rejected_views{0};   ///< left out as misread
  int available_views{0};  ///< times showing every LED of the target
  /// One standard deviation of fx, fy, cx, cy (px), then k1, k2, p1, p2, k3 (0 when fixed).
  std::array<double, 9> sigma{};
  double coverage{0.0};  ///< share of a 4 x 4 grid of the image the views' LEDs reach
};

/// @brief Calibrates the camera (fx, fy, cx, cy, plumb_bob distortion) from the views of a known
/// LED target, as a checkerboard would be: Zhang's method through OpenCV's calibrateCamera on
/// a few dozen views, then a bundle adjustment of every view (Ceres), whose covariance gives
/// each parameter's standard deviation. `initial` gives the sensor size and the starting
/// intrinsics.
/// @throws ConfigError when the target has fewer than four LEDs or there are too few views;
/// Error when the solve fails.
[[nodiscard]] Calibration calibrate_camera(const CameraModel& initial, const MarkerModel& model,
                                           std::span<const MarkerObservation> observations,
                                           const CalibrationConfig& config = {});

/// @brief Whether a camera file fits the observations: a camera refined from them (principal
/// point and k1, k2, and the focal length where the views tell it: a small far target does not
/// tell it from depth) fits clearly better than the given one. Give it observations without
/// misreads.
struct CameraFit {
  bool checked{false};  ///< enough full views to tell
  bool fits{true};
  int views{0};
  double rms_px{0.0};          ///< median over views of their RMS error, with the given camera
  double refined_rms_px{0.0};  ///< and with the refined one
  CameraModel::Config refined{};
};
[[nodiscard]] CameraFit check_camera_fit(const CameraModel& camera, const MarkerModel& model,
                                         std::span<const MarkerObservation> observations);

}  // namespace evmocap::pose
