#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/sim/motion.hpp>
#include <numbers>
#include <random>

namespace evmocap::sim {
namespace {

constexpr double kGravity_mps2 = 9.81;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

Eigen::Quaterniond yaw_rotation(double yaw_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
}

/// A path given by its position over time; attitude from heading and acceleration.
class PathMotion : public Motion {
 public:
  explicit PathMotion(PathOptions options) : options_(options) {}

  [[nodiscard]] RigidTransform pose_at(double t_s) const final {
    constexpr double kStep_s = 0.01;
    const Eigen::Vector3d p = position(t_s);
    const Eigen::Vector3d before = position(t_s - kStep_s);
    const Eigen::Vector3d after = position(t_s + kStep_s);
    const Eigen::Vector3d velocity = (after - before) / (2.0 * kStep_s);
    double yaw = options_.yaw_rad;
    if (options_.yaw_mode == YawMode::kHeading && velocity.head<2>().norm() > 1e-3)
      yaw += std::atan2(velocity.y(), velocity.x());
    Eigen::Quaterniond attitude = yaw_rotation(yaw);
    if (options_.tilt) {
      const Eigen::Vector3d acceleration = (after - 2.0 * p + before) / (kStep_s * kStep_s);
      const Eigen::Vector3d thrust = acceleration + Eigen::Vector3d(0.0, 0.0, kGravity_mps2);
      attitude = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), thrust.normalized()) *
                 attitude;
    }
    return RigidTransform(attitude.normalized(), p);
  }

 protected:
  [[nodiscard]] virtual Eigen::Vector3d position(double t_s) const = 0;

 private:
  PathOptions options_;
};

class HoverMotion final : public PathMotion {
 public:
  HoverMotion(const Eigen::Vector3d& position_m, double drift_m, double drift_hz,
              std::uint64_t seed, PathOptions options)
      : PathMotion(options), centre_(position_m), drift_m_(drift_m) {
    std::mt19937_64 random(seed);
    std::uniform_real_distribution<double> phase(0.0, kTwoPi);
    std::uniform_real_distribution<double> spread(0.7, 1.3);
    for (int axis = 0; axis < 3; ++axis)
      for (int k = 0; k < 2; ++k) {
        frequency_hz_[axis][k] = drift_hz * spread(random) * (k == 0 ? 1.0 : 2.3);
        phase_[axis][k] = phase(random);
      }
  }

 private:
  [[nodiscard]] Eigen::Vector3d position(double t_s) const override {
    Eigen::Vector3d offset;
    for (int axis = 0; axis < 3; ++axis) {
      const double scale = axis == 2 ? 0.3 : 1.0;  // height holds better than position
      offset[axis] = scale * drift_m_ *
                     (0.8 * std::sin(kTwoPi * frequency_hz_[axis][0] * t_s + phase_[axis][0]) +
                      0.2 * std::sin(kTwoPi * frequency_hz_[axis][1] * t_s + phase_[axis][1]));
    }
    return centre_ + offset;
  }

  Eigen::Vector3d centre_;
  double drift_m_;
  double frequency_hz_[3][2]{};
  double phase_[3][2]{};
};

/// Natural cubic spline per coordinate over time knots.
class SplineMotion final : public PathMotion {
 public:
  SplineMotion(std::vector<Eigen::Vector3d> points, double speed_mps, double start_s,
               PathOptions options)
      : PathMotion(options), points_(std::move(points)) {
    if (points_.size() < 2) throw ConfigError("waypoints_m", "a spline needs at least 2 points");
    if (!(speed_mps > 0.0)) throw ConfigError("speed_mps", "must be > 0");
    knots_.push_back(start_s);
    for (std::size_t i = 1; i < points_.size(); ++i) {
      const double length = (points_[i] - points_[i - 1]).norm();
      if (length <= 0.0) throw ConfigError("waypoints_m", "two consecutive points are equal");
      knots_.push_back(knots_.back() + length / speed_mps);
    }
    second_derivatives_ = solve_natural();
  }

 private:
  [[nodiscard]] std::vector<Eigen::Vector3d> solve_natural() const {
    const std::size_t n = points_.size();
    std::vector<Eigen::Vector3d> m(n, Eigen::Vector3d::Zero());
    if (n < 3) return m;
    // Tridiagonal system for interior second derivatives (Thomas algorithm).
    std::vector<double> diagonal(n, 0.0);
    std::vector<double> upper(n, 0.0);
    std::vector<Eigen::Vector3d> rhs(n, Eigen::Vector3d::Zero());
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const double h0 = knots_[i] - knots_[i - 1];
      const double h1 = knots_[i + 1] - knots_[i];
      diagonal[i] = 2.0 * (h0 + h1);
      upper[i] = h1;
      rhs[i] = 6.0 * ((points_[i + 1] - points_[i]) / h1 - (points_[i] - points_[i - 1]) / h0);
      if (i > 1) {
        const double lower = h0;
        const double factor = lower / diagonal[i - 1];
        diagonal[i] -= factor * upper[i - 1];
        rhs[i] -= factor * rhs[i - 1];
      }
    }
    for (std::size_t i = n - 2; i >= 1; --i) {
      m[i] = (rhs[i] - upper[i] * m[i + 1]) / diagonal[i];
      if (i == 1) break;
    }
    return m;
  }

  [[nodiscard]] Eigen::Vector3d position(double t_s) const override {
    if (t_s <= knots_.front()) return points_.front();
    if (t_s >= knots_.back()) return points_.back();
    const auto upper = std::upper_bound(knots_.begin(), knots_.end(), t_s);
    const auto i = static_cast<std::size_t>(upper - knots_.begin()) - 1;
    const double h = knots_[i + 1] - knots_[i];
    const double a = (knots_[i + 1] - t_s) / h;
    const double b = (t_s - knots_[i]) / h;
    return a * points_[i] + b * points_[i + 1] +
           ((a * a * a - a) * second_derivatives_[i] +
            (b * b * b - b) * second_derivatives_[i + 1]) *
               (h * h) / 6.0;
  }

  std::vector<Eigen::Vector3d> points_;
  std::vector<double> knots_;
  std::vector<Eigen::Vector3d> second_derivatives_;
};

class PolylineMotion final : public PathMotion {
 public:
  PolylineMotion(std::vector<Eigen::Vector3d> points, double speed_mps, bool loop, double start_s,
                 PathOptions options)
      : PathMotion(options), points_(std::move(points)), loop_(loop), start_s_(start_s) {
    if (points_.size() < 2) throw ConfigError("points_m", "a path needs at least 2 points");
    if (!(speed_mps > 0.0)) throw ConfigError("speed_mps", "must be > 0");
    if (loop_) points_.push_back(points_.front());
    leg_start_s_.push_back(0.0);
    for (std::size_t i = 1; i < points_.size(); ++i) {
      const double length = (points_[i] - points_[i - 1]).norm();
      if (length <= 0.0) throw ConfigError("points_m", "two consecutive points are equal");
      // Each leg takes length / speed: speed_mps is the mean speed along it.
      leg_start_s_.push_back(leg_start_s_.back() + length / speed_mps);
    }
  }

 private:
  [[nodiscard]] Eigen::Vector3d position(double t_s) const override {
    double local = t_s - start_s_;
    const double total = leg_start_s_.back();
    if (local <= 0.0) return points_.front();
    if (loop_) {
      local = std::fmod(local, total);
    } else if (local >= total) {
      return points_.back();
    }
    const auto upper = std::upper_bound(leg_start_s_.begin(), leg_start_s_.end(), local);
    const auto i =
        std::min(static_cast<std::size_t>(upper - leg_start_s_.begin()) - 1, points_.size() - 2);
    const double tau = (local - leg_start_s_[i]) / (leg_start_s_[i + 1] - leg_start_s_[i]);
    // Minimum-jerk profile: zero velocity and acceleration at each point.
    const double s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    return points_[i] + s * (points_[i + 1] - points_[i]);
  }

  std::vector<Eigen::Vector3d> points_;
  bool loop_;
  double start_s_;
  std::vector<double> leg_start_s_;
};

class CircleMotion final : public PathMotion {
 public:
  CircleMotion(const Eigen::Vector3d& centre, double radius, double period_s, double phase,
               bool figure8, PathOptions options)
      : PathMotion(options),
        centre_(centre),
        radius_(radius),
        period_s_(period_s),
        phase_(phase),
        figure8_(figure8) {
    if (!(radius_ > 0.0)) throw ConfigError("radius_m", "must be > 0");
    if (period_s_ == 0.0 || !std::isfinite(period_s_))
      throw ConfigError("period_s", "must be non-zero");
  }

 private:
  [[nodiscard]] Eigen::Vector3d position(double t_s) const override {
    const double angle = kTwoPi * t_s / period_s_ + phase_;
    if (figure8_)
      return centre_ + Eigen::Vector3d(radius_ * std::sin(angle),
                                       radius_ * std::sin(angle) * std::cos(angle), 0.0);
    return centre_ + Eigen::Vector3d(radius_ * std::cos(angle), radius_ * std::sin(angle), 0.0);
  }

  Eigen::Vector3d centre_;
  double radius_;
  double period_s_;
  double phase_;
  bool figure8_;
};

class SampledMotion final : public Motion {
 public:
  SampledMotion(Trajectory trajectory, double offset_s)
      : trajectory_(std::move(trajectory)), offset_s_(offset_s) {
    if (trajectory_.empty()) throw ConfigError("file", "the trajectory has no poses");
  }
  [[nodiscard]] RigidTransform pose_at(double t_s) const override {
    const double t = std::clamp(t_s + offset_s_, trajectory_.t_first_s(), trajectory_.t_last_s());
    return *trajectory_.at(t);
  }

 private:
  Trajectory trajectory_;
  double offset_s_;
};

class FlipMotion final : public Motion {
 public:
  FlipMotion(MotionPtr base, FlipOptions options) : base_(std::move(base)), options_(options) {
    if (!(options_.duration_s > 0.0)) throw ConfigError("duration_s", "must be > 0");
    if (options_.count < 0) throw ConfigError("count", "must be >= 0");
    if (options_.count > 1 && options_.interval_s < options_.duration_s)
      throw ConfigError("interval_s", "flips would overlap: interval_s < duration_s");
    if (options_.axis.norm() < 1e-9) throw ConfigError("axis", "must not be zero");
    options_.axis.normalize();
  }
  [[nodiscard]] RigidTransform pose_at(double t_s) const override {
    RigidTransform pose = base_->pose_at(t_s);
    const double since = t_s - options_.first_s;
    if (since < 0.0 || options_.count == 0) return pose;
    const double index = options_.count > 1 ? std::floor(since / options_.interval_s) : 0.0;
    if (index >= options_.count) return pose;
    const double local = since - index * options_.interval_s;
    if (local >= options_.duration_s) return pose;
    const double tau = local / options_.duration_s;
    const double s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    const Eigen::Quaterniond spin(Eigen::AngleAxisd(kTwoPi * s, options_.axis));
    const Eigen::Vector3d drop(0.0, 0.0, -options_.drop_m * std::sin(std::numbers::pi * tau));
    return RigidTransform((pose.rotation() * spin).normalized(), pose.translation() + drop);
  }

 private:
  MotionPtr base_;
  FlipOptions options_;
};

}  // namespace

MotionPtr make_hover(const Eigen::Vector3d& position_m, double drift_m, double drift_hz,
                     std::uint64_t seed, PathOptions options) {
  return std::make_shared<HoverMotion>(position_m, drift_m, drift_hz, seed, options);
}
MotionPtr make_spline(std::vector<Eigen::Vector3d> waypoints_m, double speed_mps, double start_s,
                      PathOptions options) {
  return std::make_shared<SplineMotion>(std::move(waypoints_m), speed_mps, start_s, options);
}
MotionPtr make_polyline(std::vector<Eigen::Vector3d> points_m, double speed_mps, bool loop,
                        double start_s, PathOptions options) {
  return std::make_shared<PolylineMotion>(std::move(points_m), speed_mps, loop, start_s, options);
}
MotionPtr make_circle(const Eigen::Vector3d& centre_m, double radius_m, double period_s,
                      double phase_rad, PathOptions options) {
  return std::make_shared<CircleMotion>(centre_m, radius_m, period_s, phase_rad, false, options);
}
MotionPtr make_figure8(const Eigen::Vector3d& centre_m, double size_m, double period_s,
                       double phase_rad, PathOptions options) {
  return std::make_shared<CircleMotion>(centre_m, size_m / 2.0, period_s, phase_rad, true, options);
}
MotionPtr make_sampled(Trajectory trajectory, double offset_s) {
  return std::make_shared<SampledMotion>(std::move(trajectory), offset_s);
}
MotionPtr make_flips(MotionPtr base, FlipOptions options) {
  return std::make_shared<FlipMotion>(std::move(base), options);
}

std::vector<Eigen::Vector3d> square_points(const Eigen::Vector3d& centre_m, double side_m) {
  const double h = side_m / 2.0;
  return {centre_m + Eigen::Vector3d(-h, -h, 0), centre_m + Eigen::Vector3d(h, -h, 0),
          centre_m + Eigen::Vector3d(h, h, 0), centre_m + Eigen::Vector3d(-h, h, 0)};
}

std::vector<Eigen::Vector3d> lawnmower_points(const Eigen::Vector3d& centre_m, double width_m,
                                              double length_m, int lanes) {
  if (lanes < 2) throw ConfigError("lanes", "a lawnmower needs at least 2 lanes");
  std::vector<Eigen::Vector3d> points;
  for (int lane = 0; lane < lanes; ++lane) {
    const double x = -width_m / 2.0 + width_m * lane / (lanes - 1);
    const double y0 = (lane % 2 == 0) ? -length_m / 2.0 : length_m / 2.0;
    points.push_back(centre_m + Eigen::Vector3d(x, y0, 0.0));
    points.push_back(centre_m + Eigen::Vector3d(x, -y0, 0.0));
  }
  return points;
}

}  // namespace evmocap::sim
