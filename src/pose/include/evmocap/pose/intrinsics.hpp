#pragma once

/// @file
/// @brief The focal length and principal point from the marker observations themselves: the
/// LED layout is a known calibration target, seen in many poses (a flip shows it at every
/// tilt), so an approximate calibration can be refined as a checkerboard's would be (Zhang's
/// method, OpenCV's calibrateCamera), with the lens distortion held as given.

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

}  // namespace evmocap::pose
