// libFuzzer target for calibration files (ROS camera_info, OpenCV, Kalibr).

#include <cstddef>
#include <cstdint>
#include <evmocap/core/error.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const evmocap::CameraModel camera = evmocap::io::parse_camera_yaml(
        std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
    static_cast<void>(camera.project(Eigen::Vector3d(0.1, 0.2, 1.0)));
    static_cast<void>(camera.unproject(Eigen::Vector2d(1.0, 2.0)));
  } catch (const evmocap::Error&) {
  }
  return 0;
}
