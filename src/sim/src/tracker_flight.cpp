#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/core/rigid_transform.hpp>
#include <evmocap/sim/tracker_flight.hpp>
#include <numbers>
#include <random>

namespace evmocap::sim {
namespace {

constexpr double kGravity_mps2 = 9.81;
constexpr double kStep_s = 0.001;
constexpr double kDegree = std::numbers::pi / 180.0;

/// A rotation whose z axis is `z` and whose x axis points along yaw as nearly as it can.
Eigen::Matrix3d attitude_from(const Eigen::Vector3d& z, double yaw_rad) {
  const Eigen::Vector3d heading(std::cos(yaw_rad), std::sin(yaw_rad), 0.0);
  Eigen::Vector3d y = z.cross(heading);
  if (y.norm() < 1e-6) y = z.unitOrthogonal();
  y.normalize();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d r;
  r << x, y, z;
  return r;
}

/// The reference: waypoints joined by minimum-jerk moves, each held a while.
struct Reference {
  struct Leg {
    double start_s;
    double move_s;
    Eigen::Vector3d from;
    Eigen::Vector3d to;
  };
  std::vector<Leg> legs;

  /// Position, velocity and acceleration at t.
  void at(double t_s, Eigen::Vector3d& p, Eigen::Vector3d& v, Eigen::Vector3d& a) const {
    auto leg = std::upper_bound(legs.begin(), legs.end(), t_s,
                                [](double t, const Leg& l) { return t < l.start_s; });
    if (leg != legs.begin()) --leg;
    const double tau = std::clamp((t_s - leg->start_s) / leg->move_s, 0.0, 1.0);
    const double s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    const double ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / leg->move_s;
    const double dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (leg->move_s * leg->move_s);
    const Eigen::Vector3d d = leg->to - leg->from;
    const bool moving = t_s > leg->start_s && tau < 1.0;
    p = leg->from + s * d;
    v = moving ? Eigen::Vector3d(ds * d) : Eigen::Vector3d::Zero();
    a = moving ? Eigen::Vector3d(dds * d) : Eigen::Vector3d::Zero();
  }
};

void check(const TrackerFlightConfig& c) {
  if (!(c.duration_s > 0.0)) throw ConfigError("duration_s", "must be > 0");
  if (!(c.row_period_s >= 0.002)) throw ConfigError("row_period_s", "must be >= 0.002");
  if (!(c.row_jitter_s >= 0.0 && c.row_jitter_s < 0.5 * c.row_period_s))
    throw ConfigError("row_jitter_s", "must be in [0, row_period_s / 2)");
  if (!(c.led_square_m > 0.0)) throw ConfigError("led_square_m", "must be > 0");
  if (!(c.led_half_angle_deg > 0.0 && c.led_half_angle_deg < 90.0))
    throw ConfigError("led_half_angle_deg", "must be in (0, 90)");
  if (!(c.min_height_m > 0.3 && c.max_height_m >= c.min_height_m))
    throw ConfigError("min_height_m", "need 0.3 < min_height_m <= max_height_m");
  if (!(c.horizontal_range_m >= 0.0)) throw ConfigError("horizontal_range_m", "must be >= 0");
  if (!(c.drag_per_s >= 0.0)) throw ConfigError("drag_per_s", "must be >= 0");
  if (!(c.gust_sigma_mps2 >= 0.0)) throw ConfigError("gust_sigma_mps2", "must be >= 0");
  if (!(c.attitude_time_constant_s > kStep_s))
    throw ConfigError("attitude_time_constant_s", "must be > 0.001");
  if (!(c.flip_interval_s >= 0.0)) throw ConfigError("flip_interval_s", "must be >= 0");
  if (!(c.flip_duration_s > 0.1)) throw ConfigError("flip_duration_s", "must be > 0.1");
}

}  // namespace

TrackerFlight simulate_tracker_flight(const TrackerFlightConfig& config, std::uint64_t seed) {
  check(config);
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto between = [&](double low, double high) {
    return low + (high - low) * uniform(random);
  };

  TrackerFlight flight{CameraModel(config.camera), {}, {}, {}, Eigen::Vector3d::Zero(), {}};
  MarkerBody body{"ardrone", {}};
  const double h = config.led_square_m / 2.0;
  const double frequencies_hz[4] = {740.0, 1030.0, 1320.0, 1610.0};
  const Eigen::Vector2d corners[4] = {{h, h}, {-h, h}, {-h, -h}, {h, -h}};
  for (int i = 0; i < 4; ++i)
    body.leds.push_back({i, frequencies_hz[i],
                         Eigen::Vector3d(corners[i].x(), corners[i].y(), config.led_height_m)});
  flight.model.bodies.push_back(body);

  // The camera on the floor, looking up (its x and y along the world's), its axis a little off
  // the vertical.
  const double tilt_about_rad = between(0.0, 2.0 * std::numbers::pi);
  const Eigen::Vector3d tilt_axis(std::cos(tilt_about_rad), std::sin(tilt_about_rad), 0.0);
  const Eigen::Matrix3d world_from_camera_rotation =
      Eigen::AngleAxisd(config.camera_tilt_deg * kDegree, tilt_axis).toRotationMatrix();
  const RigidTransform camera_from_world =
      RigidTransform(world_from_camera_rotation, Eigen::Vector3d(0.0, 0.0, 0.05)).inverse();
  flight.gravity_camera_mps2 =
      camera_from_world.rotation() * Eigen::Vector3d(0.0, 0.0, -kGravity_mps2);
  // The thrust axis, in the body frame: a little off z, about a random axis.
  const double mount_about_rad = between(0.0, 2.0 * std::numbers::pi);
  const Eigen::Matrix3d thrust_from_body =
      Eigen::AngleAxisd(config.thrust_axis_tilt_deg * kDegree,
                        Eigen::Vector3d(std::cos(mount_about_rad), std::sin(mount_about_rad), 0.0))
          .toRotationMatrix()
          .transpose();

  // Waypoints, each held a while.
  Reference reference;
  const auto waypoint = [&] {
    return Eigen::Vector3d(between(-1.0, 1.0) * config.horizontal_range_m,
                           between(-1.0, 1.0) * config.horizontal_range_m,
                           between(config.min_height_m, config.max_height_m));
  };
  Eigen::Vector3d from = waypoint();
  for (double t = 0.0; t < config.duration_s + 5.0;) {
    const Eigen::Vector3d to = waypoint();
    const double move_s = between(0.8, 2.5);
    reference.legs.push_back({t, move_s, from, to});
    t += move_s + between(0.3, 2.0);
    from = to;
  }
  // Flips: a roll or pitch through 360 degrees over the camera, away from the start.
  struct Flip {
    double start_s;
    Eigen::Vector3d axis_body;
  };
  std::vector<Flip> flips;
  if (config.flip_interval_s > 0.0)
    for (double t = 3.0 + between(0.0, config.flip_interval_s);
         t + config.flip_duration_s + 1.0 < config.duration_s;
         t +=
         config.flip_duration_s + 2.0 - config.flip_interval_s * std::log(1.0 - uniform(random)))
      flips.push_back(
          {t, uniform(random) < 0.5 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()});
  for (const Flip& f : flips)
    flight.flips_s.emplace_back(f.start_s, f.start_s + config.flip_duration_s);

  Eigen::Vector3d p_ref, v_ref, a_ref;
  reference.at(0.0, p_ref, v_ref, a_ref);
  Eigen::Vector3d position = p_ref;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d gust = Eigen::Vector3d::Zero();
  const double yaw_phase = between(0.0, 2.0 * std::numbers::pi);
  const double yaw_amplitude_rad = between(20.0, 60.0) * kDegree;
  const double yaw_period_s = between(12.0, 30.0);
  const auto yaw_at = [&](double t) {
    return yaw_phase + yaw_amplitude_rad * std::sin(2.0 * std::numbers::pi * t / yaw_period_s);
  };
  Eigen::Matrix3d world_from_thrust = attitude_from(Eigen::Vector3d::UnitZ(), yaw_at(0.0));
  std::vector<StampedPose> truth;
  const auto steps = static_cast<long>(std::ceil(config.duration_s / kStep_s));
  std::size_t next_flip = 0;
  Eigen::Matrix3d flip_start = Eigen::Matrix3d::Identity();
  for (long step = 0; step <= steps; ++step) {
    const double t = static_cast<double>(step) * kStep_s;
    const Eigen::Matrix3d world_from_body = world_from_thrust * thrust_from_body;
    truth.push_back({t, camera_from_world * RigidTransform(world_from_body, position)});
    reference.at(t, p_ref, v_ref, a_ref);
    // The position loop asks for an acceleration; the thrust vector makes it against gravity
    // and (half of) the drag, which the controller does not know exactly.
    const Eigen::Vector3d command = a_ref + 16.0 * (p_ref - position) + 8.0 * (v_ref - velocity);
    Eigen::Vector3d thrust =
        command + Eigen::Vector3d(0.0, 0.0, kGravity_mps2) + 0.5 * config.drag_per_s * velocity;
    thrust.z() = std::max(thrust.z(), 2.0);
    double thrust_mps2 = thrust.norm();
    while (next_flip < flips.size() && t >= flips[next_flip].start_s + config.flip_duration_s) {
      ++next_flip;
    }
    const bool flipping = next_flip < flips.size() && t >= flips[next_flip].start_s;
    if (flipping) {
      const Flip& flip = flips[next_flip];
      if (t - flip.start_s < kStep_s) flip_start = world_from_thrust;
      const double tau = (t - flip.start_s) / config.flip_duration_s;
      const double s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
      world_from_thrust =
          flip_start *
          Eigen::AngleAxisd(2.0 * std::numbers::pi * s, flip.axis_body).toRotationMatrix();
      // Thrust while the rotors point up (more of it to climb into the flip), none upside down.
      const double up = (world_from_thrust * Eigen::Vector3d::UnitZ()).z();
      thrust_mps2 = up > 0.3 ? 2.0 * kGravity_mps2 * up : 0.0;
    } else {
      // The attitude follows the command with a lag.
      const Eigen::Matrix3d wanted = attitude_from(thrust.normalized(), yaw_at(t));
      const Eigen::Vector3d error =
          so3_log(Eigen::Quaterniond(world_from_thrust.transpose() * wanted));
      Eigen::Vector3d rate = error / config.attitude_time_constant_s;
      if (rate.norm() > 12.0) rate *= 12.0 / rate.norm();
      world_from_thrust = world_from_thrust * so3_exp(rate * kStep_s).toRotationMatrix();
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(world_from_thrust,
                                                  Eigen::ComputeFullU | Eigen::ComputeFullV);
      world_from_thrust = svd.matrixU() * svd.matrixV().transpose();
    }
    const double keep = std::exp(-kStep_s / 1.0);
    gust = keep * gust + std::sqrt(1.0 - keep * keep) * config.gust_sigma_mps2 *
                             Eigen::Vector3d(normal(random), normal(random), 0.3 * normal(random));
    const Eigen::Vector3d acceleration =
        thrust_mps2 * (world_from_thrust * Eigen::Vector3d::UnitZ()) +
        Eigen::Vector3d(0.0, 0.0, -kGravity_mps2) - config.drag_per_s * velocity + gust;
    position += velocity * kStep_s + 0.5 * acceleration * kStep_s * kStep_s;
    velocity += acceleration * kStep_s;
  }
  flight.camera_from_body = Trajectory(std::move(truth));

  // The tracker's rows: every LED in view that faces the camera, at its exact projection.
  const double facing_cos = std::cos(config.led_half_angle_deg * kDegree);
  const CameraModel& camera = flight.camera;
  const double w = static_cast<double>(camera.width_px()) - 1.0;
  const double hgt = static_cast<double>(camera.height_px()) - 1.0;
  for (double t = config.row_period_s; t < config.duration_s;) {
    const double row_s = t + between(-1.0, 1.0) * config.row_jitter_s;
    t += config.row_period_s;
    const auto pose = flight.camera_from_body.at(row_s);
    if (!pose) continue;
    const auto t_us = static_cast<std::int64_t>(std::llround(row_s * 1e6));
    const Eigen::Vector3d facing = pose->rotation() * Eigen::Vector3d(0.0, 0.0, -1.0);
    for (const MarkerLed& led : body.leds) {
      const Eigen::Vector3d q = *pose * led.position_m;
      if (q.z() <= 0.05 || facing.dot(-q.normalized()) < facing_cos) continue;
      const auto pixel = camera.project(q);
      if (!pixel || pixel->x() < 0.0 || pixel->y() < 0.0 || pixel->x() > w || pixel->y() > hgt)
        continue;
      flight.observations.push_back({t_us, 0, led.id, pixel->x(), pixel->y(), 1.0});
    }
  }
  return flight;
}

}  // namespace evmocap::sim
