#pragma once

/// @file
/// @brief A quadrotor as a velocity-commanded vehicle (what a Tello's flight controller presents):
/// body-frame velocity and yaw-rate commands, followed after a delay with a first-order response
/// and an acceleration limit (or, as a second vehicle unlike the planners' model, through a
/// tilt-limited velocity loop, a lagging attitude and drag); drift and wind gusts push it off its
/// commands; takeoff, landing, emergency stop and a battery that drains. World frame: z up; body
/// frame: x forward, y left, z up.

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <evmocap/core/rigid_transform.hpp>
#include <random>
#include <string_view>

namespace evmocap::fleet {

/// @brief A velocity command: body frame (x forward, y left, z up), yaw rate counter-clockwise
/// seen from above.
struct VelocityCommand {
  Eigen::Vector3d body_velocity_mps{Eigen::Vector3d::Zero()};
  double yaw_rate_radps{0.0};
};

/// @brief Air moving the drone off its commands: a steady wind, gusts (an Ornstein-Uhlenbeck
/// process around it) and the small drift every optical-flow hover has.
struct WindConfig {
  Eigen::Vector3d steady_mps{Eigen::Vector3d::Zero()};
  double gust_sigma_mps{0.0};  ///< standard deviation of the gusts, each axis (z: a quarter)
  double gust_time_s{1.0};     ///< their correlation time
  double drift_sigma_mps{0.02};
  double drift_time_s{3.0};
};

/// @brief How the velocity follows the command. kFirstOrder is the model the planners assume;
/// kTilt is a different vehicle: a velocity loop that tilts the thrust (at most tilt_max_rad),
/// an attitude that lags it (second order, so the velocity overshoots), and air drag.
enum class QuadrotorDynamics : std::uint8_t { kFirstOrder, kTilt };

struct QuadrotorConfig {
  QuadrotorDynamics dynamics{QuadrotorDynamics::kFirstOrder};
  double max_speed_mps{8.0};  ///< the vehicle's, not a mission's
  double max_acceleration_mps2{4.0};
  double max_yaw_rate_radps{3.5};
  double response_time_s{0.25};  ///< first-order time constant from command to velocity
  double command_delay_s{0.05};  ///< from a command's arrival to its effect
  double tilt_max_rad{0.35};     ///< kTilt: the horizontal acceleration is at most g tan(this)
  double attitude_time_s{0.1};   ///< kTilt: 1 / the attitude loop's natural frequency
  double attitude_damping{0.6};  ///< kTilt: below 1, the attitude (and the velocity) overshoot
  double drag_per_s{0.4};        ///< kTilt: linear air drag, the velocity loop compensates it
  double takeoff_height_m{0.8};
  double takeoff_spin_up_s{1.0};  ///< motors starting before the climb
  double climb_speed_mps{0.6};    ///< takeoff and landing
  double ground_z_m{0.0};
  double battery_drain_per_s{0.13};  ///< percent of a full battery per second in flight (~13 min)
  double battery_idle_drain_per_s{0.01};
  double low_battery_percent{10.0};  ///< lands by itself below this
  WindConfig wind{};
};

enum class FlightMode : std::uint8_t {
  kLanded,
  kTakingOff,
  kFlying,
  kLanding,
  kFalling,  ///< after an emergency stop in the air
};

[[nodiscard]] constexpr std::string_view to_string(FlightMode mode) {
  switch (mode) {
    case FlightMode::kLanded:
      return "landed";
    case FlightMode::kTakingOff:
      return "taking-off";
    case FlightMode::kFlying:
      return "flying";
    case FlightMode::kLanding:
      return "landing";
    default:
      return "falling";
  }
}

struct QuadrotorState {
  double t_s{0.0};
  Eigen::Vector3d position_m{Eigen::Vector3d::Zero()};
  Eigen::Vector3d velocity_mps{Eigen::Vector3d::Zero()};  ///< world frame, air + wind
  Eigen::Vector3d acceleration_mps2{Eigen::Vector3d::Zero()};
  double yaw_rad{0.0};
  double yaw_rate_radps{0.0};
  FlightMode mode{FlightMode::kLanded};
  double battery_percent{100.0};
  double motor_time_s{0.0};
};

class Quadrotor {
 public:
  /// @throws ConfigError naming the setting when one is impossible.
  Quadrotor(QuadrotorConfig config, const Eigen::Vector3d& start_m, double yaw_rad,
            std::uint64_t seed);

  /// @brief A new velocity command arriving now (effective after the command delay). Ignored
  /// unless flying.
  void command(const VelocityCommand& command);
  /// @return false when it cannot take off (not landed, or the battery is low).
  bool takeoff();
  /// @brief Descends to the ground below and stops the motors.
  void land();
  /// @brief Motors off at once: in the air it falls.
  void emergency();
  /// @brief Sets the wind from now on (a fault: the drone does not follow its commands).
  void set_wind(const WindConfig& wind) { config_.wind = wind; }

  /// @brief Advances by `dt_s` (a few ms at most for accuracy).
  void step(double dt_s);

  [[nodiscard]] const QuadrotorState& state() const { return state_; }
  [[nodiscard]] const QuadrotorConfig& config() const { return config_; }
  /// @return world_from_body: the yaw, and the tilt a quadrotor needs for its acceleration.
  [[nodiscard]] RigidTransform pose() const;
  /// @return roll and pitch (radians, about body x then y): the tilt that thrust along a + g needs.
  [[nodiscard]] Eigen::Vector2d roll_pitch_rad() const;
  /// @return whether it has ever touched something at speed (an emergency fall's end).
  [[nodiscard]] bool crashed() const { return crashed_; }

 private:
  struct Pending {
    double effective_s;
    VelocityCommand command;
  };
  QuadrotorConfig config_;
  QuadrotorState state_;
  VelocityCommand active_{};
  std::deque<Pending> pending_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  Eigen::Vector3d gust_mps_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d drift_mps_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d air_velocity_mps_{Eigen::Vector3d::Zero()};
  // kTilt: the thrust's acceleration (what the attitude gives) and its rate of change.
  Eigen::Vector3d thrust_mps2_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d thrust_rate_mps3_{Eigen::Vector3d::Zero()};
  double mode_time_s_{0.0};  ///< time in the current mode
  bool crashed_{false};
};

}  // namespace evmocap::fleet
