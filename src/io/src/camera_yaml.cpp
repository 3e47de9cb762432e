#include <yaml-cpp/yaml.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/text_file.hpp>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <vector>

namespace evmocap::io {
namespace {

/// The first of `keys` present in `node`.
YAML::Node find(const YAML::Node& node, std::initializer_list<const char*> keys,
                std::string& found) {
  for (const char* key : keys) {
    if (node[key]) {
      found = key;
      return node[key];
    }
  }
  found = *keys.begin();
  return YAML::Node(YAML::NodeType::Undefined);
}

std::vector<double> numbers(const YAML::Node& node, const std::string& key,
                            const std::string& file) {
  const YAML::Node list = node.IsMap() && node["data"] ? node["data"] : node;
  if (!list.IsSequence())
    throw ConfigError(key, "expected a list of numbers (or a matrix with 'data')", file);
  std::vector<double> values;
  for (const YAML::Node& v : list) {
    try {
      values.push_back(v.as<double>());
    } catch (const YAML::Exception&) {
      throw ConfigError(
          key, "'" + (v.IsScalar() ? v.Scalar() : std::string("?")) + "' is not a number", file);
    }
    if (!std::isfinite(values.back())) throw ConfigError(key, "values must be finite", file);
  }
  return values;
}

std::uint32_t positive_int(const YAML::Node& node, const std::string& key,
                           const std::string& file) {
  if (!node) throw ConfigError(key, "missing", file);
  long long value = 0;
  try {
    value = node.as<long long>();
  } catch (const YAML::Exception&) {
    throw ConfigError(key, "expected a positive integer", file);
  }
  if (value <= 0 || value > 65535) throw ConfigError(key, "must be in 1..65535", file);
  return static_cast<std::uint32_t>(value);
}

CameraModel from_kalibr(const YAML::Node& cam, const std::string& file) {
  CameraModel::Config c;
  const std::string model = cam["camera_model"] ? cam["camera_model"].as<std::string>() : "pinhole";
  if (model != "pinhole")
    throw ConfigError("camera_model", "only pinhole is supported, not '" + model + "'", file);
  const std::vector<double> k = numbers(cam["intrinsics"], "intrinsics", file);
  if (k.size() != 4) throw ConfigError("intrinsics", "expected [fu, fv, pu, pv]", file);
  const std::vector<double> size = numbers(cam["resolution"], "resolution", file);
  if (size.size() != 2) throw ConfigError("resolution", "expected [width, height]", file);
  c.width_px = static_cast<std::uint32_t>(size[0]);
  c.height_px = static_cast<std::uint32_t>(size[1]);
  c.fx_px = k[0];
  c.fy_px = k[1];
  c.cx_px = k[2];
  c.cy_px = k[3];
  const std::string distortion =
      cam["distortion_model"] ? cam["distortion_model"].as<std::string>() : "none";
  const auto parsed = distortion_model_from_string(distortion);
  if (!parsed) throw ConfigError("distortion_model", "unknown model '" + distortion + "'", file);
  c.distortion = *parsed;
  if (cam["distortion_coeffs"])
    c.coefficients = numbers(cam["distortion_coeffs"], "distortion_coeffs", file);
  return CameraModel(std::move(c));
}

CameraModel from_node(const YAML::Node& root, const std::string& file) {
  if (!root.IsMap()) throw ConfigError("camera", "the file is not a YAML mapping", file);
  if (root["cam0"]) return from_kalibr(root["cam0"], file);
  if (root["intrinsics"] && root["resolution"]) return from_kalibr(root, file);

  CameraModel::Config c;
  std::string key;
  const YAML::Node width = find(root, {"image_width", "width", "imageWidth"}, key);
  const std::string width_key = key;
  const YAML::Node height = find(root, {"image_height", "height", "imageHeight"}, key);
  const std::string height_key = key;
  if (!width && !height && root["image_size"]) {
    const std::vector<double> size = numbers(root["image_size"], "image_size", file);
    if (size.size() != 2) throw ConfigError("image_size", "expected [width, height]", file);
    c.width_px = static_cast<std::uint32_t>(size[0]);
    c.height_px = static_cast<std::uint32_t>(size[1]);
  } else {
    c.width_px = positive_int(width, width_key, file);
    c.height_px = positive_int(height, height_key, file);
  }

  const YAML::Node matrix =
      find(root, {"camera_matrix", "cameraMatrix", "K", "intrinsic_matrix"}, key);
  if (!matrix) throw ConfigError(key, "missing", file);
  const std::vector<double> k = numbers(matrix, key, file);
  if (k.size() != 9)
    throw ConfigError(key, "expected 9 numbers (3x3), got " + std::to_string(k.size()), file);
  if (k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0) {
    throw ConfigError(key, "not a camera matrix (want [fx s cx; 0 fy cy; 0 0 1])", file);
  }
  c.fx_px = k[0];
  c.skew = k[1];
  c.cx_px = k[2];
  c.fy_px = k[4];
  c.cy_px = k[5];

  const YAML::Node coefficients =
      find(root, {"distortion_coefficients", "dist_coeffs", "distCoeffs", "distortion_coeffs", "D"},
           key);
  if (coefficients) c.coefficients = numbers(coefficients, key, file);
  std::string model_key;
  const YAML::Node model = find(root, {"distortion_model", "distortionModel"}, model_key);
  if (model) {
    const std::string name = model.as<std::string>();
    const auto parsed = distortion_model_from_string(name);
    if (!parsed) throw ConfigError(model_key, "unknown distortion model '" + name + "'", file);
    c.distortion = *parsed;
  } else if (root["fisheye"] && root["fisheye"].as<bool>()) {
    c.distortion = DistortionModel::kEquidistant;
  } else {
    c.distortion = c.coefficients.empty() ? DistortionModel::kNone : DistortionModel::kPlumbBob;
  }
  if (c.distortion == DistortionModel::kPlumbBob && c.coefficients.size() > 8) {
    throw ConfigError(key, "plumb_bob takes at most 8 coefficients", file);
  }
  try {
    return CameraModel(std::move(c));
  } catch (const ConfigError& e) {
    throw ConfigError(e.key(), e.detail(), file);
  }
}

std::string list(const std::vector<double>& values) {
  std::ostringstream s;
  s << std::setprecision(17);
  s << "[";
  for (std::size_t i = 0; i < values.size(); ++i) s << (i ? ", " : "") << values[i];
  s << "]";
  return s.str();
}

std::vector<double> stated_coefficients(const CameraModel& camera) {
  std::vector<double> k = camera.config().coefficients;
  // plumb_bob is stored padded to 8; write 5 unless the rational terms are used.
  if (camera.config().distortion == DistortionModel::kPlumbBob && k.size() == 8 && k[5] == 0.0 &&
      k[6] == 0.0 && k[7] == 0.0) {
    k.resize(5);
  }
  return k;
}

}  // namespace

CameraModel parse_camera_yaml(std::string_view text, const std::string& name) {
  // OpenCV writes a "%YAML:1.0" directive that is not valid YAML; drop it.
  std::string yaml(text);
  if (yaml.starts_with("%YAML")) {
    const std::size_t eol = yaml.find('\n');
    yaml.erase(0, eol == std::string::npos ? yaml.size() : eol + 1);
  }
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::ParserException& e) {
    throw FormatError("invalid YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
                          std::to_string(e.mark.column + 1) + ": " + e.msg,
                      name);
  }
  try {
    return from_node(root, name);
  } catch (const YAML::Exception& e) {
    throw FormatError("unexpected YAML content: " + e.msg, name);
  }
}

CameraModel read_camera_yaml(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open", path.string());
  std::ostringstream text;
  text << in.rdbuf();
  return parse_camera_yaml(text.str(), path.string());
}

std::string to_camera_info_yaml(const CameraModel& camera, const std::string& camera_name) {
  const CameraModel::Config& c = camera.config();
  const std::vector<double> k{c.fx_px, c.skew, c.cx_px, 0, c.fy_px, c.cy_px, 0, 0, 1};
  const std::vector<double> p{c.fx_px, c.skew, c.cx_px, 0, 0, c.fy_px, c.cy_px, 0, 0, 0, 1, 0};
  const std::vector<double> d = stated_coefficients(camera);
  std::ostringstream s;
  s << "image_width: " << c.width_px << "\n"
    << "image_height: " << c.height_px << "\n"
    << "camera_name: " << camera_name << "\n"
    << "camera_matrix:\n  rows: 3\n  cols: 3\n  data: " << list(k) << "\n"
    << "distortion_model: "
    << (c.distortion == DistortionModel::kPlumbBob && d.size() == 8 ? "rational_polynomial"
                                                                    : to_string(c.distortion))
    << "\n"
    << "distortion_coefficients:\n  rows: 1\n  cols: " << d.size() << "\n  data: " << list(d)
    << "\n"
    << "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
    << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: " << list(p) << "\n";
  return s.str();
}

std::string to_opencv_yaml(const CameraModel& camera) {
  const CameraModel::Config& c = camera.config();
  const std::vector<double> k{c.fx_px, c.skew, c.cx_px, 0, c.fy_px, c.cy_px, 0, 0, 1};
  const std::vector<double> d = stated_coefficients(camera);
  std::ostringstream s;
  s << "%YAML:1.0\n---\n"
    << "image_width: " << c.width_px << "\n"
    << "image_height: " << c.height_px << "\n"
    << "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: " << list(k)
    << "\n"
    << "distortion_model: " << to_string(c.distortion) << "\n"
    << "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: " << d.size()
    << "\n   dt: d\n   data: " << list(d) << "\n";
  return s.str();
}

void write_camera_info_yaml(const CameraModel& camera, const std::filesystem::path& path,
                            const std::string& camera_name) {
  write_text_file(path, to_camera_info_yaml(camera, camera_name));
}

void write_opencv_yaml(const CameraModel& camera, const std::filesystem::path& path) {
  write_text_file(path, to_opencv_yaml(camera));
}

}  // namespace evmocap::io
