#include <algorithm>
#include <cmath>
#include <evmocap/pose/pose_filter.hpp>
#include <limits>

namespace evmocap::pose {
namespace {

/// How the normalized image of camera point `q` moves with a left perturbation of the pose.
Eigen::Matrix<double, 2, 6> image_jacobian(const Eigen::Vector3d& q) {
  const double inv_z = 1.0 / q.z();
  Eigen::Matrix<double, 2, 3> projection;
  projection << inv_z, 0.0, -q.x() * inv_z * inv_z, 0.0, inv_z, -q.y() * inv_z * inv_z;
  Eigen::Matrix<double, 3, 6> motion;
  motion.leftCols<3>() = Eigen::Matrix3d::Identity();
  motion.rightCols<3>() = -skew(q);
  return projection * motion;
}

}  // namespace

void PoseFilter::reset(const RigidTransform& camera_from_body, double t_s) {
  pose_ = camera_from_body;
  velocity_.setZero();
  covariance_.setZero();
  covariance_.diagonal() << 0.01 * 0.01, 0.01 * 0.01, 0.01 * 0.01,  // 1 cm
      0.05 * 0.05, 0.05 * 0.05, 0.05 * 0.05,                        // 3 degrees
      1.0, 1.0, 1.0,                                                // 1 m/s
      4.0, 4.0, 4.0;                                                // 2 rad/s
  t_s_ = t_s;
  initialised_ = true;
}

void PoseFilter::reset(const RigidTransform& camera_from_body, double t_s,
                       const std::vector<FilterObservation>& observations) {
  reset(camera_from_body, t_s);
  // What the observations leave uncertain: the inverse of their information, bounded by a
  // prior of 20 cm and 30 degrees (which also keeps it invertible with three LEDs or fewer).
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  information.diagonal() << 25.0, 25.0, 25.0, 3.65, 3.65, 3.65;
  const double r_inverse = 1.0 / (config_.observation_sigma * config_.observation_sigma);
  for (const FilterObservation& o : observations) {
    const Eigen::Vector3d q = pose_ * o.point_body;
    if (q.z() <= 1e-6) continue;
    const Eigen::Matrix<double, 2, 6> h_pose = image_jacobian(q);
    information.noalias() += r_inverse * h_pose.transpose() * h_pose;
  }
  const Eigen::Matrix<double, 6, 6> left = information.inverse();
  covariance_.topLeftCorner<6, 6>() += 0.5 * (left + left.transpose());
}

void PoseFilter::predict(double t_s) {
  const double dt = t_s - t_s_;
  if (dt <= 0.0) return;
  pose_ = RigidTransform::exp(velocity_ * dt) * pose_;
  // P <- F P F^T + Q with F = [I, dt I; 0, I], block by block (no 12x12 products).
  using Block = Eigen::Matrix<double, 6, 6>;
  const Block a = covariance_.topLeftCorner<6, 6>();
  const Block b = covariance_.topRightCorner<6, 6>();
  const Block c = covariance_.bottomRightCorner<6, 6>();
  covariance_.topLeftCorner<6, 6>() = a + dt * (b + b.transpose()) + (dt * dt) * c;
  covariance_.topRightCorner<6, 6>() = b + dt * c;
  covariance_.bottomLeftCorner<6, 6>() = covariance_.topRightCorner<6, 6>().transpose();
  // White acceleration noise, integrated over dt.
  const double a2 = config_.linear_acceleration_m_s2 * config_.linear_acceleration_m_s2;
  const double alpha2 = config_.angular_acceleration_rad_s2 * config_.angular_acceleration_rad_s2;
  for (int i = 0; i < 6; ++i) {
    const double s2 = i < 3 ? a2 : alpha2;
    covariance_(i, i) += s2 * dt * dt * dt / 3.0;
    covariance_(i, i + 6) += s2 * dt * dt / 2.0;
    covariance_(i + 6, i) += s2 * dt * dt / 2.0;
    covariance_(i + 6, i + 6) += s2 * dt;
  }
  t_s_ = t_s;
}

int PoseFilter::update(double t_s, const std::vector<FilterObservation>& observations,
                       bool weigh_evidence) {
  predict(t_s);
  const RigidTransform predicted_pose = pose_;
  const Eigen::Matrix<double, 6, 1> predicted_velocity = velocity_;
  const Eigen::Matrix<double, 12, 12> predicted_covariance = covariance_;
  double worst_accepted = 0.0;  // the largest miss from the prediction of an accepted LED
  const double outvoted_miss2 =
      std::pow(config_.outvoted_max_miss_sigmas * config_.observation_sigma, 2);
  const double r = config_.observation_sigma * config_.observation_sigma;
  int used = 0;
  last_nll_ = 0.0;
  accepted_.assign(observations.size(), 0);
  // Sequential updates, one LED at a time (2x2 innovations), each gated on its own, the
  // nearest to the prediction first: a misread LED that still passes the gate (late events
  // under a strobe) would otherwise pull the pose off before the well-read ones are weighed,
  // which then fail the gate.
  // An older observation sees the pose of its own time, exp(-v age) * pose: its Jacobian is
  // h_pose for the pose and -age * h_pose for the velocity.
  const auto camera_point = [&](const FilterObservation& o) -> Eigen::Vector3d {
    const double age_s = std::max(o.age_s, 0.0);
    return age_s > 0.0 ? RigidTransform::exp(-age_s * velocity_) * (pose_ * o.point_body)
                       : pose_ * o.point_body;
  };
  order_.resize(observations.size());
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const Eigen::Vector3d q = camera_point(observations[i]);
    const double miss2 = q.z() > 1e-6
                             ? (observations[i].normalized - q.head<2>() / q.z()).squaredNorm()
                             : std::numeric_limits<double>::infinity();
    order_[i] = {miss2, i};
  }
  std::sort(order_.begin(), order_.end());
  for (const auto& [miss2, i] : order_) {
    const FilterObservation& o = observations[i];
    const double age_s = std::max(o.age_s, 0.0);
    const Eigen::Vector3d q = camera_point(o);
    if (q.z() <= 1e-6) continue;
    const Eigen::Vector2d innovation = o.normalized - q.head<2>() / q.z();
    // h = [h_pose, -age h_pose], so every product is 2x6 or 6x12.
    const Eigen::Matrix<double, 2, 6> h_pose = image_jacobian(q);
    // lazyProduct: for these sizes Eigen would otherwise call its large-matrix kernel.
    Eigen::Matrix<double, 2, 12> h_covariance = h_pose.lazyProduct(covariance_.topRows<6>());
    Eigen::Matrix2d s = h_covariance.leftCols<6>() * h_pose.transpose();
    if (age_s > 0.0) {
      h_covariance.noalias() -= age_s * h_pose.lazyProduct(covariance_.bottomRows<6>());
      s = h_covariance.leftCols<6>() * h_pose.transpose() -
          age_s * h_covariance.rightCols<6>() * h_pose.transpose();
    }
    s += r * Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d s_inverse = s.inverse();
    const double mahalanobis2 = innovation.dot(s_inverse * innovation);
    if (weigh_evidence)
      last_nll_ += 0.5 * (std::min(mahalanobis2, config_.gate_chi2) + std::log(s.determinant()));
    if (mahalanobis2 > config_.gate_chi2) continue;
    const Eigen::Matrix<double, 12, 2> gain = h_covariance.transpose() * s_inverse;
    Eigen::Matrix<double, 12, 1> correction = gain * innovation;
    // A linearised update can leap across to the mirror pose of a small, far layout, whose
    // rotation is weakly observed: one LED may turn the pose only so far.
    const double turn_rad = correction.segment<3>(3).norm();
    if (turn_rad > config_.max_correction_rad) correction *= config_.max_correction_rad / turn_rad;
    pose_ = RigidTransform::exp(correction.head<6>()) * pose_;
    velocity_ += correction.tail<6>();
    covariance_.noalias() -= gain.lazyProduct(h_covariance);
    accepted_[i] = 1;
    worst_accepted = std::max(worst_accepted, miss2);
    ++used;
  }
  // Outvoted: most of three or more LEDs failed the gate, and one that passed it lies far from
  // the prediction (under a strobe's burst, a lone LED misread a few pixels off, in a gate
  // widened by the milliseconds before without an LED): fused, it would pull the pose so far
  // that the next window's well-read LEDs fail the gate.
  if (observations.size() >= 3 && 2 * static_cast<std::size_t>(used) < observations.size() &&
      worst_accepted > outvoted_miss2) {
    pose_ = predicted_pose;
    velocity_ = predicted_velocity;
    covariance_ = predicted_covariance;
    std::fill(accepted_.begin(), accepted_.end(), 0);
    return 0;
  }
  // Rounding leaves the covariance a little asymmetric: once per update suffices.
  if (used > 0) covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();
  return used;
}

}  // namespace evmocap::pose
