#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/fleet/quadrotor.hpp>

namespace evmocap::fleet {
namespace {

constexpr double kGravity_mps2 = 9.81;
constexpr double kCrashSpeed_mps = 1.0;  // touching the ground faster than this breaks it

void require_positive(double value, const char* key) {
  if (!(value > 0.0) || !std::isfinite(value)) throw ConfigError(key, "must be > 0");
}

Eigen::Vector3d clamp_norm(const Eigen::Vector3d& v, double max_norm) {
  const double norm = v.norm();
  return norm > max_norm ? Eigen::Vector3d(v * (max_norm / norm)) : v;
}

}  // namespace

Quadrotor::Quadrotor(QuadrotorConfig config, const Eigen::Vector3d& start_m, double yaw_rad,
                     std::uint64_t seed)
    : config_(config), rng_(seed) {
  require_positive(config_.max_speed_mps, "max_speed_mps");
  require_positive(config_.max_acceleration_mps2, "max_acceleration_mps2");
  require_positive(config_.max_yaw_rate_radps, "max_yaw_rate_radps");
  require_positive(config_.response_time_s, "response_time_s");
  require_positive(config_.takeoff_height_m, "takeoff_height_m");
  require_positive(config_.climb_speed_mps, "climb_speed_mps");
  require_positive(config_.wind.gust_time_s, "wind.gust_time_s");
  require_positive(config_.wind.drift_time_s, "wind.drift_time_s");
  if (!(config_.command_delay_s >= 0.0)) throw ConfigError("command_delay_s", "must be >= 0");
  require_positive(config_.tilt_max_rad, "tilt_max_rad");
  if (config_.tilt_max_rad >= 1.4) throw ConfigError("tilt_max_rad", "must be below 80 degrees");
  require_positive(config_.attitude_time_s, "attitude_time_s");
  require_positive(config_.attitude_damping, "attitude_damping");
  if (!(config_.drag_per_s >= 0.0)) throw ConfigError("drag_per_s", "must be >= 0");
  if (!start_m.allFinite()) throw ConfigError("start_m", "must be finite");
  state_.position_m = start_m;
  state_.position_m.z() = std::max(start_m.z(), config_.ground_z_m);
  state_.yaw_rad = yaw_rad;
}

void Quadrotor::command(const VelocityCommand& command) {
  if (state_.mode != FlightMode::kFlying) return;
  VelocityCommand limited = command;
  limited.body_velocity_mps = clamp_norm(command.body_velocity_mps, config_.max_speed_mps);
  limited.yaw_rate_radps =
      std::clamp(command.yaw_rate_radps, -config_.max_yaw_rate_radps, config_.max_yaw_rate_radps);
  if (!limited.body_velocity_mps.allFinite() || !std::isfinite(limited.yaw_rate_radps)) return;
  pending_.push_back({state_.t_s + config_.command_delay_s, limited});
}

bool Quadrotor::takeoff() {
  if (state_.mode != FlightMode::kLanded || crashed_) return false;
  if (state_.battery_percent < config_.low_battery_percent) return false;
  state_.mode = FlightMode::kTakingOff;
  mode_time_s_ = 0.0;
  return true;
}

void Quadrotor::land() {
  if (state_.mode == FlightMode::kFlying || state_.mode == FlightMode::kTakingOff) {
    state_.mode = FlightMode::kLanding;
    mode_time_s_ = 0.0;
    pending_.clear();
  }
}

void Quadrotor::emergency() {
  pending_.clear();
  active_ = {};
  if (state_.mode == FlightMode::kLanded) return;
  state_.mode = state_.position_m.z() > config_.ground_z_m + 1e-3 ? FlightMode::kFalling
                                                                  : FlightMode::kLanded;
  mode_time_s_ = 0.0;
}

void Quadrotor::step(double dt_s) {
  if (!(dt_s > 0.0)) return;
  state_.t_s += dt_s;
  mode_time_s_ += dt_s;
  const bool airborne = state_.mode != FlightMode::kLanded;
  state_.battery_percent =
      std::max(0.0, state_.battery_percent - dt_s * (airborne ? config_.battery_drain_per_s
                                                              : config_.battery_idle_drain_per_s));
  if (airborne) state_.motor_time_s += dt_s;

  // The air: Ornstein-Uhlenbeck gusts and drift, exact discretisation.
  const auto ou = [&](Eigen::Vector3d& x, double sigma, double tau) {
    const double a = std::exp(-dt_s / tau);
    const double b = sigma * std::sqrt(1.0 - a * a);
    for (int i = 0; i < 3; ++i) x[i] = a * x[i] + b * normal_(rng_) * (i == 2 ? 0.25 : 1.0);
  };
  ou(gust_mps_, config_.wind.gust_sigma_mps, config_.wind.gust_time_s);
  ou(drift_mps_, config_.wind.drift_sigma_mps, config_.wind.drift_time_s);
  const Eigen::Vector3d wind_mps = config_.wind.steady_mps + gust_mps_ + drift_mps_;

  Eigen::Vector3d target_mps = Eigen::Vector3d::Zero();
  double target_yaw_rate = 0.0;
  bool wind_acts = true;
  switch (state_.mode) {
    case FlightMode::kLanded:
      state_.velocity_mps.setZero();
      state_.acceleration_mps2.setZero();
      state_.yaw_rate_radps = 0.0;
      air_velocity_mps_.setZero();
      thrust_mps2_.setZero();
      thrust_rate_mps3_.setZero();
      return;
    case FlightMode::kTakingOff: {
      wind_acts = mode_time_s_ > config_.takeoff_spin_up_s;
      if (mode_time_s_ > config_.takeoff_spin_up_s) {
        const double to_go_m =
            config_.ground_z_m + config_.takeoff_height_m - state_.position_m.z();
        target_mps.z() = std::clamp(2.0 * to_go_m, 0.0, config_.climb_speed_mps);
        if (to_go_m < 0.02) {
          state_.mode = FlightMode::kFlying;
          mode_time_s_ = 0.0;
          active_ = {};
        }
      }
      break;
    }
    case FlightMode::kFlying: {
      while (!pending_.empty() && pending_.front().effective_s <= state_.t_s) {
        active_ = pending_.front().command;
        pending_.pop_front();
      }
      const Eigen::Vector3d& b = active_.body_velocity_mps;
      const double c = std::cos(state_.yaw_rad);
      const double s = std::sin(state_.yaw_rad);
      target_mps = {c * b.x() - s * b.y(), s * b.x() + c * b.y(), b.z()};
      target_yaw_rate = active_.yaw_rate_radps;
      break;
    }
    case FlightMode::kLanding:
      target_mps.z() = -config_.climb_speed_mps;
      break;
    case FlightMode::kFalling:
      break;
  }

  if (state_.mode == FlightMode::kFalling) {
    state_.acceleration_mps2 = Eigen::Vector3d(0.0, 0.0, -kGravity_mps2);
    air_velocity_mps_ += state_.acceleration_mps2 * dt_s;
    state_.velocity_mps = air_velocity_mps_;
  } else if (config_.dynamics == QuadrotorDynamics::kTilt) {
    // A velocity loop (gain 1 / response time, drag fed forward) asks for an acceleration; the
    // thrust can tilt only so far, and the attitude follows as a damped second-order system.
    Eigen::Vector3d wanted = (target_mps - air_velocity_mps_) / config_.response_time_s +
                             config_.drag_per_s * air_velocity_mps_;
    const double horizontal_max = kGravity_mps2 * std::tan(config_.tilt_max_rad);
    const Eigen::Vector2d horizontal = wanted.head<2>();
    if (horizontal.norm() > horizontal_max)
      wanted.head<2>() = horizontal * (horizontal_max / horizontal.norm());
    wanted = clamp_norm(wanted, config_.max_acceleration_mps2);
    const double omega = 1.0 / config_.attitude_time_s;
    // Sub-steps keep the explicit integration stable whatever dt_s the caller uses.
    const int substeps = std::max(1, static_cast<int>(std::ceil(dt_s * omega / 0.2)));
    const double h = dt_s / substeps;
    for (int k = 0; k < substeps; ++k) {
      thrust_rate_mps3_ += (omega * omega * (wanted - thrust_mps2_) -
                            2.0 * config_.attitude_damping * omega * thrust_rate_mps3_) *
                           h;
      thrust_mps2_ += thrust_rate_mps3_ * h;
      // The attitude controller never tilts beyond its limit.
      const Eigen::Vector2d tilt = thrust_mps2_.head<2>();
      if (tilt.norm() > horizontal_max)
        thrust_mps2_.head<2>() = tilt * (horizontal_max / tilt.norm());
    }
    state_.acceleration_mps2 = thrust_mps2_ - config_.drag_per_s * air_velocity_mps_;
  } else {
    // First-order response of the air velocity to the command, with the acceleration limit.
    const Eigen::Vector3d wanted =
        (target_mps - air_velocity_mps_) * (1.0 - std::exp(-dt_s / config_.response_time_s)) / dt_s;
    state_.acceleration_mps2 = clamp_norm(wanted, config_.max_acceleration_mps2);
  }
  if (state_.mode != FlightMode::kFalling) {
    air_velocity_mps_ =
        clamp_norm(air_velocity_mps_ + state_.acceleration_mps2 * dt_s, config_.max_speed_mps);
    state_.velocity_mps = air_velocity_mps_ + (wind_acts ? wind_mps : Eigen::Vector3d::Zero());
    state_.yaw_rate_radps += (target_yaw_rate - state_.yaw_rate_radps) *
                             (1.0 - std::exp(-dt_s / config_.response_time_s));
    state_.yaw_rad = std::remainder(state_.yaw_rad + state_.yaw_rate_radps * dt_s, 2.0 * M_PI);
  }
  state_.position_m += state_.velocity_mps * dt_s;

  if (state_.position_m.z() <= config_.ground_z_m) {
    const double impact_mps = -state_.velocity_mps.z();
    state_.position_m.z() = config_.ground_z_m;
    if (state_.mode == FlightMode::kFalling && impact_mps > kCrashSpeed_mps) crashed_ = true;
    if (state_.mode == FlightMode::kLanding || state_.mode == FlightMode::kFalling) {
      state_.mode = FlightMode::kLanded;
      mode_time_s_ = 0.0;
      state_.velocity_mps.setZero();
      air_velocity_mps_.setZero();
      state_.acceleration_mps2.setZero();
      return;
    }
    if (state_.velocity_mps.z() < 0.0) state_.velocity_mps.z() = 0.0;
    if (air_velocity_mps_.z() < 0.0) air_velocity_mps_.z() = 0.0;
  }
  if (state_.mode == FlightMode::kFlying && state_.battery_percent < config_.low_battery_percent)
    land();
}

Eigen::Vector2d Quadrotor::roll_pitch_rad() const {
  // Thrust along a + g; in the yawed frame its forward and left parts give pitch and roll.
  const Eigen::Vector3d thrust = state_.acceleration_mps2 + Eigen::Vector3d(0, 0, kGravity_mps2);
  const double c = std::cos(state_.yaw_rad);
  const double s = std::sin(state_.yaw_rad);
  const double forward = c * thrust.x() + s * thrust.y();
  const double left = -s * thrust.x() + c * thrust.y();
  const double up = std::max(thrust.z(), 0.1);
  return {std::atan2(-left, up), std::atan2(forward, up)};
}

RigidTransform Quadrotor::pose() const {
  const Eigen::Vector2d rp = roll_pitch_rad();
  // Body x forward: a forward acceleration pitches the nose down (rotation about body y).
  const Eigen::Quaterniond q = Eigen::AngleAxisd(state_.yaw_rad, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(rp.y(), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(rp.x(), Eigen::Vector3d::UnitX());
  return RigidTransform(q, state_.position_m);
}

}  // namespace evmocap::fleet
