#pragma once

/// @file
/// @brief Pinhole camera with radial-tangential (plumb_bob, rational_polynomial) or equidistant
/// (fisheye) distortion: project, unproject, undistort a pixel.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace evmocap {

/// @brief Lens distortion models, named as ROS camera_info names them.
enum class DistortionModel {
  kNone,         ///< ideal pinhole
  kPlumbBob,     ///< radial-tangential k1 k2 p1 p2 [k3 [k4 k5 k6]] (OpenCV's model)
  kEquidistant,  ///< fisheye k1 k2 k3 k4 on the angle (OpenCV fisheye, Kannala-Brandt)
};

/// @return the ROS name of a model ("none", "plumb_bob", "equidistant").
[[nodiscard]] std::string_view to_string(DistortionModel model);
/// @return the model a ROS/OpenCV/Kalibr name denotes ("plumb_bob", "rational_polynomial",
/// "radtan", "equidistant", "fisheye", "none", ""), or nullopt for an unknown name.
[[nodiscard]] std::optional<DistortionModel> distortion_model_from_string(std::string_view name);

/// @brief A calibrated camera. Pixel (0, 0) is the centre of the top-left pixel.
class CameraModel {
 public:
  /// @brief Intrinsics and distortion; validated by the constructor.
  struct Config {
    std::uint32_t width_px{0};                           ///< image width in pixels, > 0
    std::uint32_t height_px{0};                          ///< image height in pixels, > 0
    double fx_px{0.0};                                   ///< focal length along x, pixels, > 0
    double fy_px{0.0};                                   ///< focal length along y, pixels, > 0
    double cx_px{0.0};                                   ///< principal point x, pixels
    double cy_px{0.0};                                   ///< principal point y, pixels
    double skew{0.0};                                    ///< K(0,1), usually 0
    DistortionModel distortion{DistortionModel::kNone};  ///< lens model
    /// plumb_bob: 4, 5 or 8 values (k1 k2 p1 p2 k3 k4 k5 k6); equidistant: 4 (k1..k4); none: 0
    /// or all zero.
    std::vector<double> coefficients{};
  };

  /// @throws ConfigError naming the field when the configuration is invalid.
  explicit CameraModel(Config config);

  /// @return the configuration the model was built from (coefficients padded to full length).
  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] std::uint32_t width_px() const { return config_.width_px; }
  [[nodiscard]] std::uint32_t height_px() const { return config_.height_px; }
  /// @return the 3x3 camera matrix K.
  [[nodiscard]] Eigen::Matrix3d camera_matrix() const;

  /// @brief Projects a point in camera coordinates (z forward) to a distorted pixel.
  /// @return the pixel, or nullopt when the point is behind the camera (or, for plumb_bob,
  /// so far off-axis that the polynomial no longer describes the lens).
  [[nodiscard]] std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& point_cam) const;

  /// @brief The unit bearing vector (camera frame) of the ray through a distorted pixel.
  [[nodiscard]] Eigen::Vector3d unproject(const Eigen::Vector2d& pixel) const;

  /// @brief Removes the lens distortion of a pixel: the pixel an ideal pinhole camera with the
  /// same K would have seen. Solved iteratively to < 1e-10 px.
  /// @return nullopt when the ray is at or beyond 90° off-axis (fisheye) and has no pinhole pixel.
  [[nodiscard]] std::optional<Eigen::Vector2d> undistort_pixel(const Eigen::Vector2d& pixel) const;

  /// @brief Applies the distortion to normalized image coordinates (x/z, y/z).
  [[nodiscard]] Eigen::Vector2d distort_normalized(const Eigen::Vector2d& undistorted) const;
  /// @brief d distort_normalized() / d undistorted: analytic for the radial-tangential model,
  /// by central differences for the equidistant one.
  [[nodiscard]] Eigen::Matrix2d distortion_jacobian(const Eigen::Vector2d& undistorted) const;
  /// @brief Inverts distort_normalized() iteratively.
  [[nodiscard]] Eigen::Vector2d undistort_normalized(const Eigen::Vector2d& distorted) const;

  /// @return normalized distorted coordinates of a pixel (K^-1 applied).
  [[nodiscard]] Eigen::Vector2d pixel_to_normalized(const Eigen::Vector2d& pixel) const;
  /// @return the pixel of normalized distorted coordinates (K applied).
  [[nodiscard]] Eigen::Vector2d normalized_to_pixel(const Eigen::Vector2d& normalized) const;

  /// @return true when the pixel lies inside the image, borders included.
  [[nodiscard]] bool in_image(const Eigen::Vector2d& pixel) const;

 private:
  Config config_;
};

}  // namespace evmocap
