#include <Eigen/Eigenvalues>
#include <cmath>
#include <evmocap/pose/ippe.hpp>

namespace evmocap::pose {
namespace {

/// The homography from plane points (x, y) to image points (u, v) by the normalized DLT, with
/// H(2, 2) = 1; nullopt when the plane's origin maps to infinity.
std::optional<Eigen::Matrix3d> homography(std::span<const Eigen::Vector2d> plane,
                                          std::span<const Eigen::Vector2d> image) {
  const auto n = static_cast<double>(plane.size());
  // Hartley's normalization of both point sets: centred, mean distance sqrt(2).
  const auto normalizer = [n](std::span<const Eigen::Vector2d> points) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : points) mean += p;
    mean /= n;
    double spread = 0.0;
    for (const auto& p : points) spread += (p - mean).norm();
    const double scale = spread > 0.0 ? std::sqrt(2.0) * n / spread : 1.0;
    Eigen::Matrix3d t;
    t << scale, 0.0, -scale * mean.x(), 0.0, scale, -scale * mean.y(), 0.0, 0.0, 1.0;
    return t;
  };
  const Eigen::Matrix3d t_plane = normalizer(plane), t_image = normalizer(image);
  Eigen::Matrix<double, 9, 9> normal = Eigen::Matrix<double, 9, 9>::Zero();
  for (std::size_t i = 0; i < plane.size(); ++i) {
    const Eigen::Vector3d p = t_plane * plane[i].homogeneous();
    const Eigen::Vector3d q = t_image * image[i].homogeneous();
    Eigen::Matrix<double, 9, 1> a, b;
    a << p.x(), p.y(), 1.0, 0.0, 0.0, 0.0, -q.x() * p.x(), -q.x() * p.y(), -q.x();
    b << 0.0, 0.0, 0.0, p.x(), p.y(), 1.0, -q.y() * p.x(), -q.y() * p.y(), -q.y();
    normal.noalias() += a * a.transpose() + b * b.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eigen(normal);
  if (eigen.info() != Eigen::Success) return std::nullopt;
  const Eigen::Matrix<double, 9, 1> h = eigen.eigenvectors().col(0);  // the smallest
  Eigen::Matrix3d normalized;
  normalized << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Eigen::Matrix3d result = t_image.inverse() * normalized * t_plane;
  if (!(std::abs(result(2, 2)) > 1e-12 * result.norm())) return std::nullopt;
  result /= result(2, 2);
  return result;
}

/// The least-squares translation that puts plane points, turned by `rotation`, on their images.
std::optional<Eigen::Vector3d> translation(const Eigen::Matrix3d& rotation,
                                           std::span<const Eigen::Vector2d> plane,
                                           std::span<const Eigen::Vector2d> image) {
  // u (r3.P + tz) = r1.P + tx, and likewise for v: linear in t.
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < plane.size(); ++i) {
    const Eigen::Vector3d turned = rotation.leftCols<2>() * plane[i];
    const double u = image[i].x(), v = image[i].y();
    const Eigen::Vector3d row_u(1.0, 0.0, -u), row_v(0.0, 1.0, -v);
    ata += row_u * row_u.transpose() + row_v * row_v.transpose();
    atb += row_u * (u * turned.z() - turned.x()) + row_v * (v * turned.z() - turned.y());
  }
  const Eigen::Matrix3d inverse = ata.inverse();
  if (!inverse.allFinite()) return std::nullopt;
  return inverse * atb;
}

}  // namespace

std::optional<std::array<RigidTransform, 2>> ippe(std::span<const Eigen::Vector3d> points_body,
                                                  std::span<const Eigen::Vector2d> normalized) {
  const std::size_t n = points_body.size();
  if (n < 4 || normalized.size() != n || n > 64) return std::nullopt;
  // The plane's frame: origin at the centroid, z along the normal.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points_body) centroid += p;
  centroid /= static_cast<double>(n);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points_body) scatter += (p - centroid) * (p - centroid).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> axes(scatter);
  if (axes.info() != Eigen::Success || !(axes.eigenvalues()(1) > 1e-9 * axes.eigenvalues()(2)))
    return std::nullopt;  // all on a line
  Eigen::Matrix3d body_from_plane;
  body_from_plane.col(0) = axes.eigenvectors().col(2);
  body_from_plane.col(1) = axes.eigenvectors().col(1);
  body_from_plane.col(2) = body_from_plane.col(0).cross(body_from_plane.col(1));
  std::array<Eigen::Vector2d, 64> plane_storage;
  for (std::size_t i = 0; i < n; ++i)
    plane_storage[i] = (body_from_plane.transpose() * (points_body[i] - centroid)).head<2>();
  const std::span<const Eigen::Vector2d> plane(plane_storage.data(), n);

  const auto h = homography(plane, normalized);
  if (!h) return std::nullopt;
  // The homography's Jacobian at the plane's origin, and where the origin is seen.
  const double p = (*h)(0, 2), q = (*h)(1, 2);
  Eigen::Matrix2d jacobian;
  jacobian << (*h)(0, 0) - (*h)(2, 0) * p, (*h)(0, 1) - (*h)(2, 1) * p, (*h)(1, 0) - (*h)(2, 0) * q,
      (*h)(1, 1) - (*h)(2, 1) * q;
  // The rotation taking the optical axis to the origin's line of sight.
  Eigen::Matrix3d to_sight = Eigen::Matrix3d::Identity();
  const double off_axis = std::hypot(p, q);
  if (off_axis > 0.0) {
    const double length = std::sqrt(p * p + q * q + 1.0);
    const double cos_angle = 1.0 / length, sin_angle = off_axis / length;
    Eigen::Matrix3d k;
    k << 0.0, 0.0, p / off_axis, 0.0, 0.0, q / off_axis, -p / off_axis, -q / off_axis, 0.0;
    to_sight += sin_angle * k + (1.0 - cos_angle) * k * k;
  }
  Eigen::Matrix2d b;
  b << to_sight(0, 0) - p * to_sight(2, 0), to_sight(0, 1) - p * to_sight(2, 1),
      to_sight(1, 0) - q * to_sight(2, 0), to_sight(1, 1) - q * to_sight(2, 1);
  const Eigen::Matrix2d a = b.inverse() * jacobian;
  // Its largest singular value scales the 2x2 block of the rotation.
  const Eigen::Matrix2d ata = a.transpose() * a;
  const double gamma = std::sqrt(
      0.5 *
      (ata(0, 0) + ata(1, 1) +
       std::sqrt((ata(0, 0) - ata(1, 1)) * (ata(0, 0) - ata(1, 1)) + 4.0 * ata(0, 1) * ata(0, 1))));
  if (!(gamma > 0.0) || !a.allFinite()) return std::nullopt;
  const Eigen::Matrix2d r = a / gamma;
  const double b0 = std::sqrt(std::max(0.0, 1.0 - r(0, 0) * r(0, 0) - r(1, 0) * r(1, 0)));
  double b1 = std::sqrt(std::max(0.0, 1.0 - r(0, 1) * r(0, 1) - r(1, 1) * r(1, 1)));
  if (-(r(0, 0) * r(0, 1) + r(1, 0) * r(1, 1)) < 0.0) b1 = -b1;

  std::array<RigidTransform, 2> poses;
  for (int k = 0; k < 2; ++k) {
    const double sign = k == 0 ? 1.0 : -1.0;  // the two: the plane tilted either way
    const Eigen::Vector3d x_axis(r(0, 0), r(1, 0), sign * b0), y_axis(r(0, 1), r(1, 1), sign * b1);
    Eigen::Matrix3d sight_from_plane;
    sight_from_plane << x_axis, y_axis, x_axis.cross(y_axis);
    const Eigen::Matrix3d camera_from_plane = to_sight * sight_from_plane;
    const auto t = translation(camera_from_plane, plane, normalized);
    if (!t) return std::nullopt;
    // Rounding leaves the rotation a little off orthonormal: Eigen's quaternion takes it.
    const Eigen::Matrix3d rotation = camera_from_plane * body_from_plane.transpose();
    poses[static_cast<std::size_t>(k)] =
        RigidTransform(Eigen::Quaterniond(rotation).normalized(), *t - rotation * centroid);
  }
  return poses;
}

}  // namespace evmocap::pose
