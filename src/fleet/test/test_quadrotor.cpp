#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/fleet/quadrotor.hpp>

namespace evmocap::fleet {
namespace {

QuadrotorConfig calm() {
  QuadrotorConfig config;
  config.wind.drift_sigma_mps = 0.0;
  return config;
}

void fly_for(Quadrotor& drone, double seconds, double dt_s = 0.002) {
  for (int i = 0; i < static_cast<int>(std::lround(seconds / dt_s)); ++i) drone.step(dt_s);
}

TEST(Quadrotor, TakesOffToItsHeightHoversAndLandsBelow) {
  Quadrotor drone(calm(), {1.0, 2.0, 0.0}, 0.0, 1);
  EXPECT_EQ(drone.state().mode, FlightMode::kLanded);
  ASSERT_TRUE(drone.takeoff());
  EXPECT_FALSE(drone.takeoff());
  fly_for(drone, 0.9);
  EXPECT_NEAR(drone.state().position_m.z(), 0.0, 1e-9);  // motors spinning up
  fly_for(drone, 3.0);
  EXPECT_EQ(drone.state().mode, FlightMode::kFlying);
  EXPECT_NEAR(drone.state().position_m.z(), 0.8, 0.03);
  EXPECT_NEAR(drone.state().position_m.x(), 1.0, 1e-9);
  drone.land();
  fly_for(drone, 3.0);
  EXPECT_EQ(drone.state().mode, FlightMode::kLanded);
  EXPECT_NEAR(drone.state().position_m.z(), 0.0, 1e-9);
  EXPECT_FALSE(drone.crashed());
}

TEST(Quadrotor, FollowsABodyVelocityAfterItsDelayWithAFirstOrderResponse) {
  QuadrotorConfig config = calm();
  config.response_time_s = 0.2;
  config.command_delay_s = 0.1;
  config.max_acceleration_mps2 = 100.0;
  Quadrotor drone(config, {0, 0, 0}, M_PI / 2.0, 1);  // facing +y
  drone.takeoff();
  fly_for(drone, 4.0);
  ASSERT_EQ(drone.state().mode, FlightMode::kFlying);
  VelocityCommand forward;
  forward.body_velocity_mps = {1.0, 0.0, 0.0};
  drone.command(forward);
  fly_for(drone, 0.098);
  EXPECT_NEAR(drone.state().velocity_mps.norm(), 0.0, 1e-3);  // still in the delay
  fly_for(drone, 0.2);                                        // one time constant
  EXPECT_NEAR(drone.state().velocity_mps.y(), 1.0 - std::exp(-1.0), 0.02);
  EXPECT_NEAR(drone.state().velocity_mps.x(), 0.0, 1e-9);
  fly_for(drone, 1.5);
  EXPECT_NEAR(drone.state().velocity_mps.y(), 1.0, 0.01);
  // Accelerating along +y pitched the body; at constant speed it is level again.
  EXPECT_NEAR(drone.roll_pitch_rad().norm(), 0.0, 0.01);
}

// The second vehicle, unlike the planners' model: its velocity overshoots, its tilt is capped.
TEST(Quadrotor, TheTiltVehicleOvershootsAndKeepsItsTiltLimit) {
  QuadrotorConfig config = calm();
  config.dynamics = QuadrotorDynamics::kTilt;
  config.max_acceleration_mps2 = 100.0;
  config.tilt_max_rad = 0.2;
  Quadrotor drone(config, {0, 0, 0}, 0.0, 1);
  drone.takeoff();
  fly_for(drone, 4.0);
  ASSERT_EQ(drone.state().mode, FlightMode::kFlying);
  EXPECT_NEAR(drone.state().position_m.z(), config.takeoff_height_m, 0.03);
  const auto fly_at = [&](double forward_mps, double& peak_mps, double& peak_mps2) {
    VelocityCommand command;
    command.body_velocity_mps = {forward_mps, 0.0, 0.0};
    drone.command(command);
    for (int i = 0; i < 2000; ++i) {
      drone.step(0.002);
      peak_mps = std::max(peak_mps, drone.state().velocity_mps.x());
      peak_mps2 = std::max(peak_mps2, drone.state().acceleration_mps2.head<2>().norm());
    }
  };
  double peak_mps = 0.0, peak_mps2 = 0.0;
  fly_at(0.3, peak_mps, peak_mps2);
  EXPECT_GT(peak_mps, 0.3 * 1.05);  // a first-order response never overshoots
  EXPECT_NEAR(drone.state().velocity_mps.x(), 0.3, 0.005);  // drag is compensated
  peak_mps = peak_mps2 = 0.0;
  fly_at(3.0, peak_mps, peak_mps2);  // a large step: the tilt limit holds it back
  EXPECT_LE(peak_mps2, 9.81 * std::tan(0.2) + 1e-6);
  EXPECT_GT(peak_mps2, 0.85 * 9.81 * std::tan(0.2));  // less the drag
  EXPECT_NEAR(drone.state().velocity_mps.x(), 3.0, 0.05);
  EXPECT_NEAR(drone.state().position_m.z(), config.takeoff_height_m, 0.03);
}

TEST(Quadrotor, KeepsToItsMaximumSpeedAndAcceleration) {
  QuadrotorConfig config = calm();
  Quadrotor drone(config, {0, 0, 0}, 0.0, 1);
  drone.takeoff();
  fly_for(drone, 4.0);
  VelocityCommand fast;
  fast.body_velocity_mps = {30.0, 0.0, 0.0};
  drone.command(fast);
  double peak_acceleration = 0.0;
  for (int i = 0; i < 2000; ++i) {
    drone.step(0.002);
    peak_acceleration = std::max(peak_acceleration, drone.state().acceleration_mps2.norm());
  }
  EXPECT_LE(drone.state().velocity_mps.norm(), 8.0 + 1e-9);
  EXPECT_GT(drone.state().velocity_mps.norm(), 7.9);
  EXPECT_LE(peak_acceleration, 4.0 + 1e-9);
}

TEST(Quadrotor, WindPushesItOffItsCommand) {
  QuadrotorConfig config = calm();
  config.wind.steady_mps = {0.5, 0.0, 0.0};
  Quadrotor drone(config, {0, 0, 0}, 0.0, 1);
  drone.takeoff();
  fly_for(drone, 4.0);
  const double x0 = drone.state().position_m.x();
  fly_for(drone, 2.0);  // commanded to hover
  EXPECT_NEAR(drone.state().position_m.x() - x0, 1.0, 0.01);
}

TEST(Quadrotor, AnEmergencyInTheAirFallsAndCrashes) {
  Quadrotor drone(calm(), {0, 0, 0}, 0.0, 1);
  drone.takeoff();
  fly_for(drone, 4.0);
  drone.emergency();
  EXPECT_EQ(drone.state().mode, FlightMode::kFalling);
  fly_for(drone, 1.0);
  EXPECT_EQ(drone.state().mode, FlightMode::kLanded);
  EXPECT_TRUE(drone.crashed());
  EXPECT_FALSE(drone.takeoff());
}

TEST(Quadrotor, ALowBatteryLandsAndRefusesTakeoff) {
  QuadrotorConfig config = calm();
  config.battery_drain_per_s = 10.0;
  Quadrotor drone(config, {0, 0, 0}, 0.0, 1);
  drone.takeoff();
  fly_for(drone, 12.0);
  EXPECT_EQ(drone.state().mode, FlightMode::kLanded);
  EXPECT_LT(drone.state().battery_percent, 10.0);
  EXPECT_FALSE(drone.takeoff());
}

TEST(Quadrotor, ImpossibleSettingsNameTheKey) {
  QuadrotorConfig config;
  config.response_time_s = 0.0;
  try {
    Quadrotor drone(config, {0, 0, 0}, 0.0, 1);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "response_time_s");
  }
}

}  // namespace
}  // namespace evmocap::fleet
