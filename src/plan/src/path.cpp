#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/plan/path.hpp>
#include <numbers>

namespace evmocap::plan {
namespace {

using Eigen::Vector3d;

/// Rotates the closed loop so that it starts at the point nearest `from`, and closes it.
std::vector<Vector3d> start_nearest(std::vector<Vector3d> loop, const Vector3d& from) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < loop.size(); ++i)
    if ((loop[i] - from).head<2>().norm() < (loop[best] - from).head<2>().norm()) best = i;
  std::rotate(loop.begin(), loop.begin() + static_cast<std::ptrdiff_t>(best), loop.end());
  loop.push_back(loop.front());
  return loop;
}

/// Turns an open shape about `centre` (by quarter turns) and reverses it so that it starts as
/// near `from` as it can.
std::vector<Vector3d> orient_open(const std::vector<Vector3d>& shape, const Vector3d& centre,
                                  const Vector3d& from) {
  std::vector<Vector3d> best;
  double best_distance = std::numeric_limits<double>::infinity();
  for (int quarter = 0; quarter < 4; ++quarter) {
    const double angle = quarter * std::numbers::pi / 2.0;
    const double c = std::cos(angle);
    const double s = std::sin(angle);
    std::vector<Vector3d> turned;
    for (const Vector3d& p : shape) {
      const Vector3d d = p - centre;
      turned.push_back(centre + Vector3d(c * d.x() - s * d.y(), s * d.x() + c * d.y(), d.z()));
    }
    for (int reverse = 0; reverse < 2; ++reverse) {
      if (reverse) std::reverse(turned.begin(), turned.end());
      const double distance = (turned.front() - from).head<2>().norm();
      if (distance < best_distance - 1e-9) {
        best_distance = distance;
        best = turned;
      }
    }
  }
  return best;
}

}  // namespace

PathShape path_shape(const std::string& name) {
  if (name == "square") return PathShape::kSquare;
  if (name == "circle") return PathShape::kCircle;
  if (name == "lawnmower") return PathShape::kLawnmower;
  if (name == "spline") return PathShape::kSpline;
  throw ConfigError("path", "'" + name + "' is not square, circle, lawnmower or spline");
}

std::vector<Vector3d> shape_waypoints(PathShape shape, const Vector3d& centre_m, double size_m,
                                      const Vector3d& from_m, int lanes) {
  if (!(size_m > 0.0) || !std::isfinite(size_m)) throw ConfigError("size_m", "must be > 0");
  const double h = size_m / 2.0;
  switch (shape) {
    case PathShape::kSquare:
      return start_nearest({centre_m + Vector3d(-h, -h, 0), centre_m + Vector3d(h, -h, 0),
                            centre_m + Vector3d(h, h, 0), centre_m + Vector3d(-h, h, 0)},
                           from_m);
    case PathShape::kCircle: {
      std::vector<Vector3d> loop;
      constexpr int kPoints = 16;
      for (int i = 0; i < kPoints; ++i) {
        const double angle = 2.0 * std::numbers::pi * i / kPoints;
        loop.push_back(centre_m + Vector3d(h * std::cos(angle), h * std::sin(angle), 0.0));
      }
      return start_nearest(std::move(loop), from_m);
    }
    case PathShape::kLawnmower: {
      if (lanes < 2) throw ConfigError("lanes", "a lawnmower needs at least 2 lanes");
      std::vector<Vector3d> points;
      for (int lane = 0; lane < lanes; ++lane) {
        const double x = -h + size_m * lane / (lanes - 1);
        const double y0 = (lane % 2 == 0) ? -h : h;
        points.push_back(centre_m + Vector3d(x, y0, 0.0));
        points.push_back(centre_m + Vector3d(x, -y0, 0.0));
      }
      return orient_open(points, centre_m, from_m);
    }
    case PathShape::kSpline: {
      const std::vector<Vector3d> knots{
          centre_m + Vector3d(-h, -h, 0), centre_m + Vector3d(-h / 2, h / 2, 0), centre_m,
          centre_m + Vector3d(h / 2, -h / 2, 0), centre_m + Vector3d(h, h, 0)};
      return orient_open(sample_spline(knots, 0.05), centre_m, from_m);
    }
  }
  return {};
}

std::vector<Vector3d> sample_spline(const std::vector<Vector3d>& knots, double spacing_m) {
  if (knots.size() < 2) throw ConfigError("waypoints_m", "a spline needs two points or more");
  if (!(spacing_m > 0.0)) throw ConfigError("spacing_m", "must be > 0");
  const std::size_t n = knots.size();
  std::vector<double> t(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) {
    const double chord = (knots[i] - knots[i - 1]).norm();
    if (!(chord > 1e-9)) throw ConfigError("waypoints_m", "two consecutive points are the same");
    t[i] = t[i - 1] + chord;
  }
  // Natural cubic spline: second derivatives M from a tridiagonal system (Eigen solves it).
  Eigen::MatrixXd a =
      Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n), 3);
  a(0, 0) = 1.0;
  a(static_cast<Eigen::Index>(n - 1), static_cast<Eigen::Index>(n - 1)) = 1.0;
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    const double h0 = t[i] - t[i - 1];
    const double h1 = t[i + 1] - t[i];
    a(r, r - 1) = h0 / 6.0;
    a(r, r) = (h0 + h1) / 3.0;
    a(r, r + 1) = h1 / 6.0;
    b.row(r) = ((knots[i + 1] - knots[i]) / h1 - (knots[i] - knots[i - 1]) / h0).transpose();
  }
  const Eigen::MatrixXd m = a.partialPivLu().solve(b);
  std::vector<Vector3d> samples;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double h = t[i + 1] - t[i];
    const int steps = std::max(1, static_cast<int>(std::ceil(h / spacing_m)));
    const Vector3d m0 = m.row(static_cast<Eigen::Index>(i)).transpose();
    const Vector3d m1 = m.row(static_cast<Eigen::Index>(i + 1)).transpose();
    for (int k = 0; k < steps; ++k) {
      const double s = h * k / steps;
      const double u = (h - s) / h;
      const double w = s / h;
      samples.push_back(u * knots[i] + w * knots[i + 1] +
                        ((u * u * u - u) * m0 + (w * w * w - w) * m1) * (h * h / 6.0));
    }
  }
  samples.push_back(knots.back());
  return samples;
}

Corridor::Corridor(std::vector<Vector3d> points_m, double half_width_m)
    : half_width_m_(half_width_m) {
  if (!(half_width_m > 0.0) || !std::isfinite(half_width_m))
    throw ConfigError("corridor_half_width_m", "must be > 0");
  for (const Vector3d& p : points_m) {
    if (!p.allFinite()) throw ConfigError("waypoints_m", "a waypoint is not finite");
    if (points_.empty() || (p - points_.back()).norm() > 1e-6) points_.push_back(p);
  }
  if (points_.size() < 2) throw ConfigError("waypoints_m", "a path needs two distinct points");
  arc_.assign(points_.size(), 0.0);
  for (std::size_t i = 1; i < points_.size(); ++i)
    arc_[i] = arc_[i - 1] + (points_[i] - points_[i - 1]).norm();
}

Vector3d Corridor::point_at(double arc_m) const {
  const std::size_t i = segment_at(arc_m);
  const double length = arc_[i + 1] - arc_[i];
  const double f = std::clamp((arc_m - arc_[i]) / length, 0.0, 1.0);
  return points_[i] + f * (points_[i + 1] - points_[i]);
}

std::size_t Corridor::segment_at(double arc_m) const {
  const auto it = std::upper_bound(arc_.begin(), arc_.end(), arc_m);
  const auto index = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, it - arc_.begin() - 1));
  return std::min(index, segments() - 1);
}

PathPoint Corridor::nearest(const Vector3d& p, std::size_t first, std::size_t last) const {
  last = std::min(last, segments() - 1);
  first = std::min(first, last);
  PathPoint best;
  best.distance_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = first; i <= last; ++i) {
    const Vector3d d = points_[i + 1] - points_[i];
    const double f = std::clamp((p - points_[i]).dot(d) / d.squaredNorm(), 0.0, 1.0);
    const Vector3d q = points_[i] + f * d;
    const double distance = (p - q).norm();
    if (distance < best.distance_m) {
      best = {q, arc_[i] + f * (arc_[i + 1] - arc_[i]), distance, i};
    }
  }
  return best;
}

}  // namespace evmocap::plan
