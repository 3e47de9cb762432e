#pragma once

/// @file
/// @brief Camera calibration files: ROS camera_info YAML (what camera_calibration writes),
/// OpenCV FileStorage YAML, and Kalibr camchain YAML (read only).

#include <evmocap/core/camera_model.hpp>
#include <filesystem>
#include <string>
#include <string_view>

namespace evmocap::io {

/// @brief Reads a calibration file, detecting its dialect.
/// @throws IoError when unreadable; FormatError on invalid YAML (with line and column);
/// ConfigError naming the key that is missing or wrong.
[[nodiscard]] CameraModel read_camera_yaml(const std::filesystem::path& path);
/// @brief Parses calibration text; `name` is used in error messages.
[[nodiscard]] CameraModel parse_camera_yaml(std::string_view text, const std::string& name);

/// @return the model as ROS camera_info YAML (rectification identity, projection = [K | 0]).
[[nodiscard]] std::string to_camera_info_yaml(const CameraModel& camera,
                                              const std::string& camera_name = "evmocap");
/// @return the model as OpenCV FileStorage YAML (%YAML:1.0, !!opencv-matrix).
[[nodiscard]] std::string to_opencv_yaml(const CameraModel& camera);
/// @brief Writes to_camera_info_yaml() to a file. @throws IoError.
void write_camera_info_yaml(const CameraModel& camera, const std::filesystem::path& path,
                            const std::string& camera_name = "evmocap");
/// @brief Writes to_opencv_yaml() to a file. @throws IoError.
void write_opencv_yaml(const CameraModel& camera, const std::filesystem::path& path);

}  // namespace evmocap::io
