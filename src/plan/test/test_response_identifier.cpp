// The identifier watches the fleet's quadrotor (first order or tilt-limited) answer commands it
// is sent, as a planner's loop would: one command and one noisy position per 0.1 s step.

#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/fleet/quadrotor.hpp>
#include <evmocap/plan/response_identifier.hpp>
#include <random>

namespace evmocap::plan {
namespace {

using Eigen::Vector3d;

struct Flown {
  ResponseModel best;
  bool judged{false};
  ResponseModel assumed;
};

/// Flies `drone` for `seconds` on commands that change every `change_s` (a crossing's dodges),
/// observed with `noise_m` of mocap noise per axis.
Flown watch(fleet::QuadrotorConfig vehicle, double seconds, double change_s, double noise_m,
            std::uint64_t seed, double observe_from_s = 0.0) {
  vehicle.takeoff_spin_up_s = 0.0;
  fleet::Quadrotor drone(vehicle, Vector3d::Zero(), 0.0, seed);
  drone.takeoff();
  while (drone.state().mode != fleet::FlightMode::kFlying) drone.step(0.002);
  ResponseIdentifier identifier;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> command(-0.6, 0.6);
  std::normal_distribution<double> noise(0.0, noise_m);
  Vector3d in_force = Vector3d::Zero();
  double next_change_s = 0.0;
  for (double t = 0.0; t < seconds; t += 0.1) {
    const Vector3d p = drone.state().position_m;
    const Vector3d seen = p + Vector3d(noise(rng), noise(rng), noise(rng));
    if (t >= observe_from_s) identifier.observe(t, seen);
    if (t >= next_change_s - 1e-9) {
      next_change_s += change_s;
      in_force = Vector3d(command(rng), command(rng), 0.3 * command(rng));
    }
    identifier.command(t, in_force);
    fleet::VelocityCommand c;
    c.body_velocity_mps = in_force;  // yaw 0: body and world axes agree
    drone.command(c);
    for (int k = 0; k < 50; ++k) drone.step(0.002);
  }
  return {identifier.best(), identifier.judged(), identifier.assumed()};
}

fleet::QuadrotorConfig vehicle(double delay_s, double response_s) {
  fleet::QuadrotorConfig config;
  config.command_delay_s = delay_s;
  config.response_time_s = response_s;
  config.max_acceleration_mps2 = 20.0;
  config.wind.steady_mps = {0.15, -0.1, 0.0};  // a push the identifier must not take for a lag
  return config;
}

TEST(ResponseIdentifier, FindsADelayAndResponseUnlikeTheMissionsModel) {
  const Flown f = watch(vehicle(0.15, 0.5), 8.0, 0.5, 0.002, 3);
  ASSERT_TRUE(f.judged);
  EXPECT_DOUBLE_EQ(f.best.delay_s, 0.15);
  EXPECT_DOUBLE_EQ(f.best.response_time_s, 0.5);
  // What is left is the mocap's noise and the drift's changes (a few mm a step).
  EXPECT_LT(f.best.rms_m, 0.008);
  EXPECT_LT(f.best.rms_m, 0.3 * f.assumed.rms_m);
}

TEST(ResponseIdentifier, KeepsTheMissionsModelWhenItIsRight) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    // Under a centimetre of mocap noise, and in steady flight (watched after the first
    // command's answer), nothing says otherwise.
    const Flown noisy = watch(vehicle(0.05, 0.25), 8.0, 0.5, 0.01, seed);
    EXPECT_DOUBLE_EQ(noisy.best.delay_s, 0.05) << seed;
    EXPECT_DOUBLE_EQ(noisy.best.response_time_s, 0.25) << seed;
    const Flown steady = watch(vehicle(0.2, 0.5), 9.0, 100.0, 0.002, seed, 3.0);
    EXPECT_TRUE(steady.judged);
    EXPECT_DOUBLE_EQ(steady.best.delay_s, 0.05) << seed;
  }
}

TEST(ResponseIdentifier, GivesTheTiltVehicleALongerLagThanAssumed) {
  fleet::QuadrotorConfig config = vehicle(0.1, 0.25);
  config.dynamics = fleet::QuadrotorDynamics::kTilt;
  const Flown f = watch(config, 8.0, 0.5, 0.002, 4);
  ASSERT_TRUE(f.judged);
  // Delay plus attitude lag, as one first-order model: later than the 50 ms assumed.
  EXPECT_GE(f.best.delay_s + f.best.response_time_s, 0.1 + 0.25);
  EXPECT_GT(f.best.delay_s, 0.05);
}

TEST(ResponseIdentifier, ImpossibleSettingsNameTheKey) {
  ResponseIdentifierConfig config;
  config.window_steps = 2;
  try {
    ResponseIdentifier identifier(config);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "window_steps");
  }
}

}  // namespace
}  // namespace evmocap::plan
