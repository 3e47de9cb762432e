#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/camera_yaml.hpp>

#include "test_support.hpp"

namespace evmocap::io {
namespace {

// As ROS camera_calibration writes it.
constexpr const char* kRosCameraInfo = R"(image_width: 640
image_height: 480
camera_name: prophesee
camera_matrix:
  rows: 3
  cols: 3
  data: [552.5, 0, 318.2, 0, 551.9, 241.7, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.221, 0.05, 0.0011, -0.0007, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [552.5, 0, 318.2, 0, 0, 551.9, 241.7, 0, 0, 0, 1, 0]
)";

// As OpenCV's calibration sample writes it.
constexpr const char* kOpenCv = R"(%YAML:1.0
---
calibration_time: "Mon Dec 14 10:00:00 2026"
image_width: 346
image_height: 260
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.5e+02, 0., 1.73e+02, 0., 2.51e+02, 1.3e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -3.5e-01, 1.5e-01, 0., 0., 0. ]
avg_reprojection_error: 0.21
)";

constexpr const char* kKalibr = R"(cam0:
  camera_model: pinhole
  intrinsics: [200.5, 201.0, 120.0, 90.0]
  distortion_model: equidistant
  distortion_coeffs: [0.01, -0.002, 0.0003, -0.00004]
  resolution: [240, 180]
  rostopic: /dvs/events
)";

TEST(CameraYaml, ReadsRosCameraInfo) {
  const CameraModel cam = parse_camera_yaml(kRosCameraInfo, "ros.yaml");
  EXPECT_EQ(cam.width_px(), 640u);
  EXPECT_EQ(cam.height_px(), 480u);
  EXPECT_DOUBLE_EQ(cam.config().fx_px, 552.5);
  EXPECT_DOUBLE_EQ(cam.config().fy_px, 551.9);
  EXPECT_DOUBLE_EQ(cam.config().cx_px, 318.2);
  EXPECT_DOUBLE_EQ(cam.config().cy_px, 241.7);
  EXPECT_EQ(cam.config().distortion, DistortionModel::kPlumbBob);
  EXPECT_DOUBLE_EQ(cam.config().coefficients[0], -0.221);
  EXPECT_DOUBLE_EQ(cam.config().coefficients[3], -0.0007);
}

TEST(CameraYaml, ReadsOpenCvFileStorage) {
  const CameraModel cam = parse_camera_yaml(kOpenCv, "opencv.yaml");
  EXPECT_EQ(cam.width_px(), 346u);
  EXPECT_DOUBLE_EQ(cam.config().fx_px, 250.0);
  EXPECT_DOUBLE_EQ(cam.config().cy_px, 130.0);
  EXPECT_EQ(cam.config().distortion, DistortionModel::kPlumbBob);  // implied by the coefficients
  EXPECT_DOUBLE_EQ(cam.config().coefficients[1], 0.15);
}

TEST(CameraYaml, ReadsKalibrCamchain) {
  const CameraModel cam = parse_camera_yaml(kKalibr, "camchain.yaml");
  EXPECT_EQ(cam.width_px(), 240u);
  EXPECT_DOUBLE_EQ(cam.config().fy_px, 201.0);
  EXPECT_EQ(cam.config().distortion, DistortionModel::kEquidistant);
  EXPECT_DOUBLE_EQ(cam.config().coefficients[3], -0.00004);
}

TEST(CameraYaml, BothWrittenDialectsReadBackExactly) {
  CameraModel::Config c;
  c.width_px = 1280;
  c.height_px = 720;
  c.fx_px = 1000.123456789012;
  c.fy_px = 999.987654321;
  c.cx_px = 640.5;
  c.cy_px = 359.25;
  for (const auto& [model, k] : std::vector<std::pair<DistortionModel, std::vector<double>>>{
           {DistortionModel::kNone, {}},
           {DistortionModel::kPlumbBob, {-0.1, 0.02, 1e-4, -2e-4, 0.003}},
           {DistortionModel::kPlumbBob, {-0.1, 0.02, 1e-4, -2e-4, 0.003, 0.1, 0.01, 0.001}},
           {DistortionModel::kEquidistant, {0.1, 0.01, 0.001, 0.0001}}}) {
    c.distortion = model;
    c.coefficients = k;
    const CameraModel original(c);
    for (const std::string& text : {to_camera_info_yaml(original), to_opencv_yaml(original)}) {
      const CameraModel back = parse_camera_yaml(text, "written.yaml");
      EXPECT_EQ(back.width_px(), original.width_px());
      EXPECT_EQ(back.config().fx_px, original.config().fx_px);
      EXPECT_EQ(back.config().fy_px, original.config().fy_px);
      EXPECT_EQ(back.config().distortion, original.config().distortion);
      EXPECT_EQ(back.config().coefficients, original.config().coefficients) << text;
    }
  }
  test::TempDir dir;
  write_camera_info_yaml(CameraModel(c), dir / "cam.yaml");
  EXPECT_EQ(read_camera_yaml(dir / "cam.yaml").config().cx_px, 640.5);
}

std::string config_error_key(const std::string& text) {
  try {
    static_cast<void>(parse_camera_yaml(text, "bad.yaml"));
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "bad.yaml");
    return e.key();
  }
  return "no error";
}

TEST(CameraYaml, ErrorsNameTheKeyAtFault) {
  EXPECT_EQ(config_error_key("image_height: 480\ncamera_matrix: {data: [1,0,0,0,1,0,0,0,1]}\n"),
            "image_width");
  EXPECT_EQ(config_error_key("image_width: 640\nimage_height: 480\n"), "camera_matrix");
  EXPECT_EQ(
      config_error_key("image_width: 640\nimage_height: 480\ncamera_matrix: {data: [1,0,0,0,1]}\n"),
      "camera_matrix");
  EXPECT_EQ(
      config_error_key(
          "image_width: 640\nimage_height: 480\ncamera_matrix: {data: [1,0,0,0,1,0,0,0,2]}\n"),
      "camera_matrix");
  EXPECT_EQ(
      config_error_key(
          "image_width: 640\nimage_height: 480\ncamera_matrix: {data: [0,0,0,0,1,0,0,0,1]}\n"),
      "fx");
  EXPECT_EQ(config_error_key(
                "image_width: -5\nimage_height: 480\ncamera_matrix: {data: [1,0,0,0,1,0,0,0,1]}\n"),
            "image_width");
  EXPECT_EQ(
      config_error_key(std::string(kRosCameraInfo) + "distortion_model_unused: x\n").size() > 0,
      true);
  std::string wrong_model = kRosCameraInfo;
  wrong_model.replace(wrong_model.find("plumb_bob"), 9, "mei");
  EXPECT_EQ(config_error_key(wrong_model), "distortion_model");
  std::string bad_number = kRosCameraInfo;
  bad_number.replace(bad_number.find("552.5"), 5, "abc");
  EXPECT_EQ(config_error_key(bad_number), "camera_matrix");
}

TEST(CameraYaml, InvalidYamlIsAFormatErrorWithTheLine) {
  try {
    static_cast<void>(parse_camera_yaml("image_width: 640\ncamera_matrix: [1, 2\n", "broken.yaml"));
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.yaml: invalid YAML at line"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(static_cast<void>(read_camera_yaml("/nonexistent/cam.yaml")), IoError);
}

}  // namespace
}  // namespace evmocap::io
