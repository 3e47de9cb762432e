#pragma once

/// @file
/// @brief Waypoint paths (the paper's Figure 4 shapes: square, circle, lawnmower, cubic spline,
/// or any list) and the flight corridor around one: a tube of a half width about the polyline
/// through its waypoints, with arc-length lookups for the planner's progress.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace evmocap::plan {

enum class PathShape { kSquare, kCircle, kLawnmower, kSpline };

/// @return the shape a name gives: square, circle, lawnmower or spline.
/// @throws ConfigError("path") for another name.
[[nodiscard]] PathShape path_shape(const std::string& name);

/// @brief A shape's waypoints: the square's corners (side `size_m`) and back to the first, a
/// circle of diameter `size_m` as 16 points around and back, a lawnmower of `lanes` lanes over
/// `size_m` x `size_m`, or a cubic spline (an S through five knots over `size_m`) sampled every
/// 5 cm. Centred on `centre_m`, at its height; the first waypoint is the one nearest `from_m`
/// (square and circle), or the shape turns so that its start is (lawnmower, spline).
[[nodiscard]] std::vector<Eigen::Vector3d> shape_waypoints(PathShape shape,
                                                           const Eigen::Vector3d& centre_m,
                                                           double size_m,
                                                           const Eigen::Vector3d& from_m,
                                                           int lanes = 3);

/// @brief A natural cubic spline through `knots`, parametrised by chord length, sampled every
/// `spacing_m` of chord.
[[nodiscard]] std::vector<Eigen::Vector3d> sample_spline(const std::vector<Eigen::Vector3d>& knots,
                                                         double spacing_m);

/// @brief The nearest point of a polyline to a point.
struct PathPoint {
  Eigen::Vector3d point_m{Eigen::Vector3d::Zero()};
  double arc_m{0.0};       ///< arc length from the start
  double distance_m{0.0};  ///< from the query point
  std::size_t segment{0};
};

/// @brief A polyline with a corridor of `half_width_m` around it.
class Corridor {
 public:
  /// @throws ConfigError when there are fewer than two distinct points or the width is not > 0.
  Corridor(std::vector<Eigen::Vector3d> points_m, double half_width_m);

  [[nodiscard]] const std::vector<Eigen::Vector3d>& points() const { return points_; }
  [[nodiscard]] double half_width_m() const { return half_width_m_; }
  [[nodiscard]] double length_m() const { return arc_.back(); }
  [[nodiscard]] std::size_t segments() const { return points_.size() - 1; }
  /// @return the arc length at which segment `i` starts.
  [[nodiscard]] double segment_start_m(std::size_t i) const { return arc_[i]; }
  /// @return the point at arc length `arc_m` (clamped to the ends).
  [[nodiscard]] Eigen::Vector3d point_at(double arc_m) const;
  /// @return the segment that arc length `arc_m` lies on.
  [[nodiscard]] std::size_t segment_at(double arc_m) const;
  /// @return the nearest point on segments first..last (inclusive).
  [[nodiscard]] PathPoint nearest(const Eigen::Vector3d& p, std::size_t first,
                                  std::size_t last) const;
  /// @return the nearest point on the whole polyline.
  [[nodiscard]] PathPoint nearest(const Eigen::Vector3d& p) const {
    return nearest(p, 0, segments() - 1);
  }
  /// @return whether `p` is inside the corridor (within the half width of some segment).
  [[nodiscard]] bool contains(const Eigen::Vector3d& p) const {
    return nearest(p).distance_m <= half_width_m_;
  }

 private:
  std::vector<Eigen::Vector3d> points_;
  std::vector<double> arc_;
  double half_width_m_;
};

}  // namespace evmocap::plan
