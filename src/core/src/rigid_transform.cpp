#include <Eigen/Dense>
#include <cmath>
#include <evmocap/core/rigid_transform.hpp>

namespace evmocap {
namespace {

constexpr double kSeriesBelowRad = 1e-2;  // exp() of smaller turns by Taylor series

Eigen::Matrix3d orthonormalize(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) *= -1.0;
    r = u * svd.matrixV().transpose();
  }
  return r;
}

/// The left Jacobian V of SO(3), which maps the translation part of a twist to t.
Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d w = skew(phi);
  if (theta < 1e-8) return Eigen::Matrix3d::Identity() + 0.5 * w + w * w / 6.0;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / t2 * w +
         (theta - std::sin(theta)) / (t2 * theta) * w * w;
}

Eigen::Matrix3d left_jacobian_inverse(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d w = skew(phi);
  if (theta < 1e-8) return Eigen::Matrix3d::Identity() - 0.5 * w + w * w / 12.0;
  const double t2 = theta * theta;
  const double coefficient = (1.0 - theta * std::sin(theta) / (2.0 * (1.0 - std::cos(theta)))) / t2;
  return Eigen::Matrix3d::Identity() - 0.5 * w + coefficient * w * w;
}

}  // namespace

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Quaterniond so3_exp(const Eigen::Vector3d& phi_rad) {
  const double theta = phi_rad.norm();
  if (theta < 1e-10) {
    return Eigen::Quaterniond(1.0, 0.5 * phi_rad.x(), 0.5 * phi_rad.y(), 0.5 * phi_rad.z())
        .normalized();
  }
  return Eigen::Quaterniond(Eigen::AngleAxisd(theta, phi_rad / theta));
}

Eigen::Vector3d so3_log(const Eigen::Quaterniond& rotation) {
  Eigen::Quaterniond q = rotation.normalized();
  if (q.w() < 0) q.coeffs() *= -1.0;  // shortest representative, angle <= pi
  const double sin_half = q.vec().norm();
  if (sin_half < 1e-10) return 2.0 * q.vec();
  const double angle = 2.0 * std::atan2(sin_half, q.w());
  return q.vec() * (angle / sin_half);
}

double rotation_angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return so3_log(a.conjugate() * b).norm();
}

RigidTransform::RigidTransform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation)
    : rotation_(Eigen::Quaterniond(orthonormalize(rotation)).normalized()),
      translation_(translation) {}

Eigen::Matrix4d RigidTransform::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_matrix();
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

RigidTransform RigidTransform::from_matrix(const Eigen::Matrix4d& matrix) {
  return {Eigen::Matrix3d(matrix.topLeftCorner<3, 3>()),
          Eigen::Vector3d(matrix.topRightCorner<3, 1>())};
}

RigidTransform RigidTransform::inverse() const {
  const Eigen::Quaterniond inverse_rotation = rotation_.conjugate();
  return {inverse_rotation, -(inverse_rotation * translation_)};
}

RigidTransform RigidTransform::exp(const Eigen::Matrix<double, 6, 1>& twist) {
  const Eigen::Vector3d rho = twist.head<3>();
  const Eigen::Vector3d phi = twist.tail<3>();
  const double theta2 = phi.squaredNorm();
  if (theta2 >= kSeriesBelowRad * kSeriesBelowRad) return {so3_exp(phi), left_jacobian(phi) * rho};
  // A filter's corrections are tiny turns: Taylor series to theta^6 (the next terms are below
  // 1e-17 there), and no sine or cosine. V rho = rho + a phi x rho + b phi x (phi x rho).
  const double t2 = theta2, t4 = t2 * t2, t6 = t4 * t2;
  const double cos_half = 1.0 - t2 / 8.0 + t4 / 384.0 - t6 / 46080.0;
  const double sin_half_over_theta = 0.5 - t2 / 48.0 + t4 / 3840.0 - t6 / 645120.0;
  const double a = 0.5 - t2 / 24.0 + t4 / 720.0 - t6 / 40320.0;
  const double b = 1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0 - t6 / 362880.0;
  const Eigen::Vector3d turned = phi.cross(rho);
  const Eigen::Vector3d v = sin_half_over_theta * phi;
  return {Eigen::Quaterniond(cos_half, v.x(), v.y(), v.z()),
          rho + a * turned + b * phi.cross(turned)};
}

Eigen::Matrix<double, 6, 1> RigidTransform::log() const {
  const Eigen::Vector3d phi = so3_log(rotation_);
  Eigen::Matrix<double, 6, 1> twist;
  twist.head<3>() = left_jacobian_inverse(phi) * translation_;
  twist.tail<3>() = phi;
  return twist;
}

RigidTransform RigidTransform::interpolate(const RigidTransform& a, const RigidTransform& b,
                                           double alpha) {
  return {a.rotation_.slerp(alpha, b.rotation_),
          (1.0 - alpha) * a.translation_ + alpha * b.translation_};
}

bool RigidTransform::is_approx(const RigidTransform& other, double rotation_tolerance_rad,
                               double translation_tolerance_m) const {
  return rotation_angle_between(rotation_, other.rotation_) <= rotation_tolerance_rad &&
         (translation_ - other.translation_).norm() <= translation_tolerance_m;
}

}  // namespace evmocap
