#pragma once

/// @file
/// @brief How bodies move: hover with drift, cubic-spline waypoint paths, circles, figure-8s,
/// square and lawnmower patterns, flips, and timed poses from a file. Translational paths tilt
/// the body the way a quadrotor must to accelerate (thrust along a + g).

#include <cstdint>
#include <evmocap/core/rigid_transform.hpp>
#include <evmocap/core/trajectory.hpp>
#include <memory>
#include <vector>

namespace evmocap::sim {

/// @brief A body's pose over time: world_from_body at t (seconds from the scenario start).
class Motion {
 public:
  virtual ~Motion() = default;
  [[nodiscard]] virtual RigidTransform pose_at(double t_s) const = 0;

 protected:
  Motion() = default;
  Motion(const Motion&) = default;
  Motion& operator=(const Motion&) = default;
};

using MotionPtr = std::shared_ptr<const Motion>;

/// @brief How a translational path sets the heading.
enum class YawMode { kFixed, kHeading };

/// @brief Options shared by every translational path.
struct PathOptions {
  double yaw_rad{0.0};  ///< heading (kFixed) or offset to the heading (kHeading)
  YawMode yaw_mode{YawMode::kFixed};
  bool tilt{true};  ///< tilt along the acceleration, as a quadrotor does
};

/// @brief Hovering at `position_m` with a slow random-looking drift of about `drift_m`.
[[nodiscard]] MotionPtr make_hover(const Eigen::Vector3d& position_m, double drift_m,
                                   double drift_hz, std::uint64_t seed, PathOptions options);
/// @brief A natural cubic spline through the waypoints, at about `speed_mps` (time knots from
/// chord lengths); holds the last point at the end.
[[nodiscard]] MotionPtr make_spline(std::vector<Eigen::Vector3d> waypoints_m, double speed_mps,
                                    double start_s, PathOptions options);
/// @brief Straight legs between the points with a smooth stop at each (how a waypoint follower
/// flies a square or lawnmower pattern); `loop` returns to the first point and repeats.
[[nodiscard]] MotionPtr make_polyline(std::vector<Eigen::Vector3d> points_m, double speed_mps,
                                      bool loop, double start_s, PathOptions options);
/// @brief A horizontal circle, one turn per `period_s` (negative: clockwise).
[[nodiscard]] MotionPtr make_circle(const Eigen::Vector3d& centre_m, double radius_m,
                                    double period_s, double phase_rad, PathOptions options);
/// @brief A horizontal figure-8 (lemniscate of Gerono), `size_m` wide, one loop per `period_s`.
[[nodiscard]] MotionPtr make_figure8(const Eigen::Vector3d& centre_m, double size_m,
                                     double period_s, double phase_rad, PathOptions options);
/// @brief Poses from samples (e.g. a TUM file), interpolated; the ends are held. `offset_s`
/// is added to the scenario time before the lookup.
[[nodiscard]] MotionPtr make_sampled(Trajectory trajectory, double offset_s);

/// @brief Flips (full 360-degree rotations) about a body axis, laid over another motion.
struct FlipOptions {
  double first_s{1.0};     ///< start of the first flip
  double interval_s{1.5};  ///< start-to-start
  int count{1};
  double duration_s{0.56};              ///< the thesis' mean flip time
  Eigen::Vector3d axis{1.0, 0.0, 0.0};  ///< body axis (x: a roll)
  double drop_m{0.1};                   ///< height lost during a flip
};
[[nodiscard]] MotionPtr make_flips(MotionPtr base, FlipOptions options);

/// @return the corners of a square of side `side_m` around `centre_m` (counter-clockwise).
[[nodiscard]] std::vector<Eigen::Vector3d> square_points(const Eigen::Vector3d& centre_m,
                                                         double side_m);
/// @return a lawnmower (boustrophedon) pattern of `lanes` lanes covering width x length.
[[nodiscard]] std::vector<Eigen::Vector3d> lawnmower_points(const Eigen::Vector3d& centre_m,
                                                            double width_m, double length_m,
                                                            int lanes);

}  // namespace evmocap::sim
