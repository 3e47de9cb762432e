#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/error.hpp>
#include <string>
#include <utility>

namespace evmocap {
namespace {

constexpr std::size_t kPlumbBobCoefficients = 8;     // k1 k2 p1 p2 k3 k4 k5 k6
constexpr std::size_t kEquidistantCoefficients = 4;  // k1 k2 k3 k4
constexpr int kMaxUndistortIterations = 50;

bool finite(double v) {
  return std::isfinite(v);
}

/// theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
double equidistant_theta_d(const std::vector<double>& k, double theta) {
  const double t2 = theta * theta;
  return theta * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
}

/// Inverts equidistant_theta_d() by Newton's method.
double equidistant_theta(const std::vector<double>& k, double theta_d) {
  double theta = theta_d;
  for (int i = 0; i < kMaxUndistortIterations; ++i) {
    const double t2 = theta * theta;
    const double f = equidistant_theta_d(k, theta) - theta_d;
    const double df =
        1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])));
    if (std::abs(df) < 1e-15) break;
    const double step = f / df;
    theta -= step;
    if (std::abs(step) < 1e-15) break;
  }
  return theta;
}

/// The rational radial-tangential model at p, and its Jacobian d distorted / d p.
Eigen::Vector2d plumb_bob(const std::vector<double>& k, const Eigen::Vector2d& p,
                          Eigen::Matrix2d& jacobian) {
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double numerator = 1.0 + k[0] * r2 + k[1] * r4 + k[4] * r6;
  const double denominator = 1.0 + k[5] * r2 + k[6] * r4 + k[7] * r6;
  const double radial = numerator / denominator;
  const double d_numerator = k[0] + 2.0 * k[1] * r2 + 3.0 * k[4] * r4;  // d / d r2
  const double d_denominator = k[5] + 2.0 * k[6] * r2 + 3.0 * k[7] * r4;
  const double d_radial =
      (d_numerator * denominator - numerator * d_denominator) / (denominator * denominator);
  const double p1 = k[2], p2 = k[3];
  jacobian(0, 0) = radial + 2.0 * x * x * d_radial + 2.0 * p1 * y + 6.0 * p2 * x;
  jacobian(0, 1) = 2.0 * x * y * d_radial + 2.0 * p1 * x + 2.0 * p2 * y;
  jacobian(1, 0) = 2.0 * x * y * d_radial + 2.0 * p1 * x + 2.0 * p2 * y;
  jacobian(1, 1) = radial + 2.0 * y * y * d_radial + 6.0 * p1 * y + 2.0 * p2 * x;
  return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
          y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

}  // namespace

std::string_view to_string(DistortionModel model) {
  switch (model) {
    case DistortionModel::kNone:
      return "none";
    case DistortionModel::kPlumbBob:
      return "plumb_bob";
    case DistortionModel::kEquidistant:
      return "equidistant";
  }
  return "none";
}

std::optional<DistortionModel> distortion_model_from_string(std::string_view name) {
  if (name.empty() || name == "none" || name == "pinhole") return DistortionModel::kNone;
  if (name == "plumb_bob" || name == "rational_polynomial" || name == "radtan" ||
      name == "radial-tangential") {
    return DistortionModel::kPlumbBob;
  }
  if (name == "equidistant" || name == "fisheye" || name == "kannala_brandt") {
    return DistortionModel::kEquidistant;
  }
  return std::nullopt;
}

CameraModel::CameraModel(Config config) : config_(std::move(config)) {
  Config& c = config_;
  if (c.width_px == 0) throw ConfigError("image_width", "must be > 0");
  if (c.height_px == 0) throw ConfigError("image_height", "must be > 0");
  if (!(finite(c.fx_px) && c.fx_px > 0)) throw ConfigError("fx", "focal length must be > 0");
  if (!(finite(c.fy_px) && c.fy_px > 0)) throw ConfigError("fy", "focal length must be > 0");
  if (!finite(c.cx_px) || !finite(c.cy_px) || !finite(c.skew)) {
    throw ConfigError("camera_matrix", "principal point and skew must be finite");
  }
  for (double k : c.coefficients) {
    if (!finite(k)) throw ConfigError("distortion_coefficients", "must be finite");
  }
  const std::size_t n = c.coefficients.size();
  switch (c.distortion) {
    case DistortionModel::kNone:
      if (std::any_of(c.coefficients.begin(), c.coefficients.end(),
                      [](double k) { return k != 0.0; })) {
        throw ConfigError("distortion_coefficients",
                          "non-zero coefficients need a distortion model");
      }
      c.coefficients.clear();
      break;
    case DistortionModel::kPlumbBob:
      if (n != 0 && n != 4 && n != 5 && n != 8) {
        throw ConfigError("distortion_coefficients",
                          "plumb_bob takes 4, 5 or 8 coefficients, got " + std::to_string(n));
      }
      c.coefficients.resize(kPlumbBobCoefficients, 0.0);
      break;
    case DistortionModel::kEquidistant:
      if (n != 0 && n != kEquidistantCoefficients) {
        throw ConfigError("distortion_coefficients",
                          "equidistant takes 4 coefficients, got " + std::to_string(n));
      }
      c.coefficients.resize(kEquidistantCoefficients, 0.0);
      break;
  }
}

Eigen::Matrix3d CameraModel::camera_matrix() const {
  Eigen::Matrix3d k;
  k << config_.fx_px, config_.skew, config_.cx_px, 0.0, config_.fy_px, config_.cy_px, 0.0, 0.0, 1.0;
  return k;
}

Eigen::Vector2d CameraModel::pixel_to_normalized(const Eigen::Vector2d& pixel) const {
  const double y = (pixel.y() - config_.cy_px) / config_.fy_px;
  const double x = (pixel.x() - config_.cx_px - config_.skew * y) / config_.fx_px;
  return {x, y};
}

Eigen::Vector2d CameraModel::normalized_to_pixel(const Eigen::Vector2d& normalized) const {
  return {config_.fx_px * normalized.x() + config_.skew * normalized.y() + config_.cx_px,
          config_.fy_px * normalized.y() + config_.cy_px};
}

Eigen::Vector2d CameraModel::distort_normalized(const Eigen::Vector2d& p) const {
  const std::vector<double>& k = config_.coefficients;
  const double x = p.x(), y = p.y();
  switch (config_.distortion) {
    case DistortionModel::kNone:
      return p;
    case DistortionModel::kPlumbBob: {
      Eigen::Matrix2d unused;
      return plumb_bob(k, p, unused);
    }
    case DistortionModel::kEquidistant: {
      const double r = std::sqrt(x * x + y * y);
      if (r < 1e-12) return p;
      const double theta_d = equidistant_theta_d(k, std::atan(r));
      return p * (theta_d / r);
    }
  }
  return p;
}

Eigen::Matrix2d CameraModel::distortion_jacobian(const Eigen::Vector2d& undistorted) const {
  Eigen::Matrix2d jacobian = Eigen::Matrix2d::Identity();
  switch (config_.distortion) {
    case DistortionModel::kNone:
      break;
    case DistortionModel::kPlumbBob:
      plumb_bob(config_.coefficients, undistorted, jacobian);
      break;
    case DistortionModel::kEquidistant: {
      constexpr double h = 1e-7;
      for (int axis = 0; axis < 2; ++axis) {
        const Eigen::Vector2d step = h * Eigen::Vector2d::Unit(axis);
        jacobian.col(axis) =
            (distort_normalized(undistorted + step) - distort_normalized(undistorted - step)) /
            (2.0 * h);
      }
      break;
    }
  }
  return jacobian;
}

Eigen::Vector2d CameraModel::undistort_normalized(const Eigen::Vector2d& distorted) const {
  if (config_.distortion == DistortionModel::kNone) return distorted;
  if (config_.distortion == DistortionModel::kEquidistant) {
    const double theta_d = distorted.norm();
    if (theta_d < 1e-12) return distorted;
    double theta = equidistant_theta(config_.coefficients, theta_d);
    // Beyond 90° off-axis a pinhole point does not exist; clamp just inside.
    theta = std::min(theta, 1.5707963267948966 - 1e-9);
    return distorted * (std::tan(theta) / theta_d);
  }
  // Newton on distort(p) = distorted, with the model's analytic Jacobian.
  Eigen::Vector2d p = distorted;
  for (int i = 0; i < kMaxUndistortIterations; ++i) {
    Eigen::Matrix2d jacobian;
    const Eigen::Vector2d residual = plumb_bob(config_.coefficients, p, jacobian) - distorted;
    if (residual.squaredNorm() < 1e-26) break;
    const double determinant = jacobian.determinant();
    if (!(std::abs(determinant) > 1e-300)) break;
    const Eigen::Vector2d step =
        Eigen::Vector2d(jacobian(1, 1) * residual.x() - jacobian(0, 1) * residual.y(),
                        jacobian(0, 0) * residual.y() - jacobian(1, 0) * residual.x()) /
        determinant;
    if (!step.allFinite()) break;
    p -= step;
  }
  return p;
}

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& point_cam) const {
  if (config_.distortion == DistortionModel::kEquidistant) {
    // The fisheye model is defined on the angle, so it also covers points at or behind 90°.
    const double r = point_cam.head<2>().norm();
    if (r < 1e-15) {
      if (point_cam.z() <= 0) return std::nullopt;
      return normalized_to_pixel(Eigen::Vector2d::Zero());
    }
    const double theta_d = equidistant_theta_d(config_.coefficients, std::atan2(r, point_cam.z()));
    return normalized_to_pixel(point_cam.head<2>() * (theta_d / r));
  }
  if (point_cam.z() <= 1e-12) return std::nullopt;
  const Eigen::Vector2d normalized = point_cam.head<2>() / point_cam.z();
  return normalized_to_pixel(distort_normalized(normalized));
}

Eigen::Vector3d CameraModel::unproject(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d distorted = pixel_to_normalized(pixel);
  if (config_.distortion == DistortionModel::kEquidistant) {
    const double theta_d = distorted.norm();
    if (theta_d < 1e-15) return Eigen::Vector3d::UnitZ();
    const double theta = equidistant_theta(config_.coefficients, theta_d);
    const Eigen::Vector2d direction = distorted / theta_d;
    return {std::sin(theta) * direction.x(), std::sin(theta) * direction.y(), std::cos(theta)};
  }
  const Eigen::Vector2d p = undistort_normalized(distorted);
  return Eigen::Vector3d(p.x(), p.y(), 1.0).normalized();
}

std::optional<Eigen::Vector2d> CameraModel::undistort_pixel(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector3d ray = unproject(pixel);
  if (ray.z() <= 1e-12) return std::nullopt;
  return normalized_to_pixel(ray.head<2>() / ray.z());
}

bool CameraModel::in_image(const Eigen::Vector2d& pixel) const {
  return pixel.x() >= -0.5 && pixel.y() >= -0.5 &&
         pixel.x() <= static_cast<double>(config_.width_px) - 0.5 &&
         pixel.y() <= static_cast<double>(config_.height_px) - 0.5;
}

}  // namespace evmocap
