#include <Eigen/Dense>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/plan/state_estimator.hpp>

namespace evmocap::plan {

StateEstimator::StateEstimator(const Eigen::Vector3d& position_m, double t_s,
                               StateEstimatorConfig config)
    : config_(config), t_s_(t_s), position_m_(position_m) {
  if (!(config_.response_time_s > 0.0)) throw ConfigError("response_time_s", "must be > 0");
  if (!(config_.acceleration_noise_mps2 >= 0.0))
    throw ConfigError("acceleration_noise_mps2", "must be >= 0");
  const double s = config_.initial_sigma_m;
  covariance_ << s * s, 0.0, 0.0, 0.01;
}

void StateEstimator::predict(double t_s, const Eigen::Vector3d& command_mps) {
  const double dt = t_s - t_s_;
  if (!(dt > 0.0)) return;
  t_s_ = t_s;
  const double tau = config_.response_time_s;
  const double e = std::exp(-dt / tau);
  const double c1 = tau * (1.0 - e);
  position_m_ += velocity_mps_ * c1 + command_mps * (dt - c1);
  velocity_mps_ = velocity_mps_ * e + command_mps * (1.0 - e);
  Eigen::Matrix2d f;
  f << 1.0, c1, 0.0, e;
  // White acceleration noise, the usual discretisation.
  const double q = config_.acceleration_noise_mps2 * config_.acceleration_noise_mps2;
  Eigen::Matrix2d noise;
  noise << dt * dt * dt / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt;
  covariance_ = f * covariance_ * f.transpose() + q * noise;
}

void StateEstimator::update(const Eigen::Vector3d& position_m, double sigma_m) {
  const double r = sigma_m * sigma_m;
  const double s = covariance_(0, 0) + r;
  const Eigen::Vector2d gain = covariance_.col(0) / s;
  const Eigen::Vector3d innovation = position_m - position_m_;
  position_m_ += gain(0) * innovation;
  velocity_mps_ += gain(1) * innovation;
  Eigen::Matrix2d i_kh = Eigen::Matrix2d::Identity();
  i_kh(0, 0) -= gain(0);
  i_kh(1, 0) -= gain(1);
  // Joseph form: stays symmetric and positive.
  covariance_ = i_kh * covariance_ * i_kh.transpose() + r * gain * gain.transpose();
}

void StateEstimator::reset(const Eigen::Vector3d& position_m, const Eigen::Vector3d& velocity_mps) {
  position_m_ = position_m;
  velocity_mps_ = velocity_mps;
  const double s = config_.initial_sigma_m;
  covariance_ << s * s, 0.0, 0.0, 0.01;
}

double StateEstimator::position_sigma_m() const {
  return std::sqrt(covariance_(0, 0));
}

double StateEstimator::mahalanobis2(const Eigen::Vector3d& position_m, double sigma_m) const {
  return (position_m - position_m_).squaredNorm() / (covariance_(0, 0) + sigma_m * sigma_m);
}

}  // namespace evmocap::plan
