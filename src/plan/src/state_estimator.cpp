#include <Eigen/Dense>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/plan/state_estimator.hpp>

namespace evmocap::plan {

StateEstimator::StateEstimator(const Eigen::Vector3d& position_m, double t_s,
                               StateEstimatorConfig config)
    : config_(config), t_s_(t_s) {
  if (!(config_.response_time_s > 0.0)) throw ConfigError("response_time_s", "must be > 0");
  if (!(config_.acceleration_noise_mps2 >= 0.0))
    throw ConfigError("acceleration_noise_mps2", "must be >= 0");
  if (!(config_.drift_change_mps >= 0.0)) throw ConfigError("drift_change_mps", "must be >= 0");
  state_.setZero();
  state_.row(0) = position_m.transpose();
  const double s = config_.initial_sigma_m;
  covariance_ = Eigen::Vector3d(s * s, 0.01, 0.01).asDiagonal();
}

void StateEstimator::predict(double t_s, const Eigen::Vector3d& command_mps) {
  const double dt = t_s - t_s_;
  if (!(dt > 0.0)) return;
  t_s_ = t_s;
  const double tau = config_.response_time_s;
  const double e = std::exp(-dt / tau);
  const double c1 = tau * (1.0 - e);
  Eigen::Matrix3d f;
  f << 1.0, c1, dt, 0.0, e, 0.0, 0.0, 0.0, 1.0;
  const Eigen::RowVector3d u = command_mps.transpose();
  state_ = f * state_;
  state_.row(0) += (dt - c1) * u;
  state_.row(1) += (1.0 - e) * u;
  // White acceleration noise on the air velocity, a random walk of the drift.
  const double qa = config_.acceleration_noise_mps2 * config_.acceleration_noise_mps2;
  const double qw = config_.drift_change_mps * config_.drift_change_mps;
  Eigen::Matrix3d noise = Eigen::Matrix3d::Zero();
  noise(0, 0) = (qa + qw) * dt * dt * dt / 3.0;
  noise(0, 1) = noise(1, 0) = qa * dt * dt / 2.0;
  noise(0, 2) = noise(2, 0) = qw * dt * dt / 2.0;
  noise(1, 1) = qa * dt;
  noise(2, 2) = qw * dt;
  covariance_ = f * covariance_ * f.transpose() + noise;
  const double max_variance = config_.max_sigma_m * config_.max_sigma_m;
  if (covariance_(0, 0) > max_variance) covariance_ *= max_variance / covariance_(0, 0);
}

void StateEstimator::set_response_time(double response_time_s) {
  if (!(response_time_s > 0.0)) throw ConfigError("response_time_s", "must be > 0");
  config_.response_time_s = response_time_s;
}

void StateEstimator::hold(double t_s) {
  t_s_ = std::max(t_s_, t_s);
}

void StateEstimator::update(const Eigen::Vector3d& position_m, double sigma_m) {
  const double r = sigma_m * sigma_m;
  const double s = covariance_(0, 0) + r;
  const Eigen::Vector3d gain = covariance_.col(0) / s;
  const Eigen::RowVector3d innovation = (position_m - this->position_m()).transpose();
  state_ += gain * innovation;
  Eigen::Matrix3d i_kh = Eigen::Matrix3d::Identity();
  i_kh.col(0) -= gain;
  // Joseph form: stays symmetric and positive.
  covariance_ = i_kh * covariance_ * i_kh.transpose() + r * gain * gain.transpose();
}

void StateEstimator::update_velocity(const Eigen::Vector3d& velocity_mps, double sigma_mps) {
  // H = [0, 1, 1]: the ground velocity is the air velocity plus the drift.
  const Eigen::RowVector3d h(0.0, 1.0, 1.0);
  const double s = h * covariance_ * h.transpose() + sigma_mps * sigma_mps;
  const Eigen::Vector3d gain = covariance_ * h.transpose() / s;
  const Eigen::RowVector3d innovation = (velocity_mps - this->velocity_mps()).transpose();
  state_ += gain * innovation;
  const Eigen::Matrix3d i_kh = Eigen::Matrix3d::Identity() - gain * h;
  covariance_ =
      i_kh * covariance_ * i_kh.transpose() + sigma_mps * sigma_mps * gain * gain.transpose();
}

double StateEstimator::position_sigma_m() const {
  return std::sqrt(covariance_(0, 0));
}

double StateEstimator::mahalanobis2(const Eigen::Vector3d& position_m, double sigma_m) const {
  return (position_m - this->position_m()).squaredNorm() / (covariance_(0, 0) + sigma_m * sigma_m);
}

}  // namespace evmocap::plan
