#pragma once

/// @file
/// @brief Rigid transforms (rotation + translation) on Eigen, with SO(3)/SE(3) exp and log.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace evmocap {

/// @brief A rigid transform T_a_b that maps points of frame b into frame a:
/// p_a = R_a_b p_b + t_a_b. The rotation is stored as a unit quaternion.
class RigidTransform {
 public:
  /// @brief The identity.
  RigidTransform() = default;
  /// @param rotation any non-zero quaternion; normalized here.
  /// @param translation translation, metres.
  RigidTransform(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : rotation_(rotation.normalized()), translation_(translation) {}
  /// @param rotation a rotation matrix (orthonormalized here).
  RigidTransform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation);

  /// @return the homogeneous 4x4 matrix.
  [[nodiscard]] Eigen::Matrix4d matrix() const;
  /// @brief Builds from a homogeneous 4x4 matrix (top-left block orthonormalized).
  [[nodiscard]] static RigidTransform from_matrix(const Eigen::Matrix4d& matrix);

  [[nodiscard]] const Eigen::Quaterniond& rotation() const { return rotation_; }
  [[nodiscard]] Eigen::Matrix3d rotation_matrix() const { return rotation_.toRotationMatrix(); }
  [[nodiscard]] const Eigen::Vector3d& translation() const { return translation_; }

  /// @return T_a_c = T_a_b * T_b_c.
  [[nodiscard]] RigidTransform operator*(const RigidTransform& other) const {
    return {rotation_ * other.rotation_, rotation_ * other.translation_ + translation_};
  }
  /// @return p_a = T_a_b * p_b.
  [[nodiscard]] Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation_ * point + translation_;
  }
  /// @return T_b_a.
  [[nodiscard]] RigidTransform inverse() const;

  /// @brief Exponential map of a twist [rho (translation part), phi (rotation vector, rad)].
  [[nodiscard]] static RigidTransform exp(const Eigen::Matrix<double, 6, 1>& twist);
  /// @brief Logarithm: the twist [rho, phi] with exp(log(T)) == T, |phi| <= pi.
  [[nodiscard]] Eigen::Matrix<double, 6, 1> log() const;

  /// @brief Interpolates position linearly and rotation by slerp.
  /// @param alpha 0 gives a, 1 gives b.
  [[nodiscard]] static RigidTransform interpolate(const RigidTransform& a, const RigidTransform& b,
                                                  double alpha);

  /// @return true when rotation and translation agree within the given tolerances.
  [[nodiscard]] bool is_approx(const RigidTransform& other, double rotation_tolerance_rad = 1e-9,
                               double translation_tolerance_m = 1e-9) const;

 private:
  Eigen::Quaterniond rotation_{Eigen::Quaterniond::Identity()};
  Eigen::Vector3d translation_{Eigen::Vector3d::Zero()};
};

/// @brief SO(3) exponential: rotation of angle |phi| about phi/|phi|.
[[nodiscard]] Eigen::Quaterniond so3_exp(const Eigen::Vector3d& phi_rad);
/// @brief SO(3) logarithm: the rotation vector, |result| <= pi.
[[nodiscard]] Eigen::Vector3d so3_log(const Eigen::Quaterniond& rotation);
/// @brief The skew-symmetric (cross-product) matrix of v.
[[nodiscard]] Eigen::Matrix3d skew(const Eigen::Vector3d& v);
/// @return the angle of the rotation a^-1 b, radians in [0, pi].
[[nodiscard]] double rotation_angle_between(const Eigen::Quaterniond& a,
                                            const Eigen::Quaterniond& b);

}  // namespace evmocap
