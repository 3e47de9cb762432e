#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <evmocap/core/error.hpp>
#include <evmocap/pose/held_observations.hpp>
#include <evmocap/pose/pose_smoother.hpp>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <numbers>

namespace evmocap::pose {
namespace {

constexpr double kGravity_mps2 = 9.81;
constexpr double kDegree = std::numbers::pi / 180.0;
constexpr double kMinFacingCos = 0.05;  // LEDs seen this edge-on or more: facing away
constexpr int kTangent = 15;            // a knot's tangent: rotation 3, [p v a] 9, rate 3
// The thrust axis off the body's z axis (how the LED board sits: a degree or two). Looser, it
// takes up the tilt a tracker's bias gives the LEDs (3 degrees let it wander 11 off on the
// thesis' hover with gravity given).
constexpr double kThrustAxisSigma_deg = 1.0;
constexpr double kGravitySigma_deg = 5.0;    // gravity off the initial poses' mean axis
constexpr double kEdge_s = 0.06;             // a stretch's first rows, which may be misread
constexpr std::size_t kEdgeRows = 6;         // ... and at least this many (a pause among them)
constexpr double kEdgeWeakening = 3.0;       // how much noisier they count in a first solve
constexpr double kEdgeTurn_deg = 30.0;       // more turn than this from the settled pose: misread
constexpr double kFlipRate_rad_s = 6.0;      // tilting faster, a drone flips rather than flies
constexpr double kMaxTurnRate_rad_s = 40.0;  // no drone turns faster (a flip: up to ~20)
constexpr double kMinTurnStep_s = 0.005;     // a turn is judged over this at least
// The rotation prior's residuals beyond this many sigmas weigh less: a flip's start turns far
// faster than flying does, and the LEDs must be free to follow it.
constexpr double kTurnRobustness = 3.0;
constexpr double kMirror_deg = 15.0;        // an initial tilt this far from the physics': a mirror?
constexpr double kShortStretch_s = 1.0;     // shorter, a stretch's physics may not tell its mirror
constexpr double kMirrorMargin_s = 0.1;     // a flip's mirror test reaches this far either side
constexpr double kMirrorSplit_s = 0.05;     // a mirror test's splits are this far apart at least
constexpr double kBranchesMeet_deg = 20.0;  // a pose this near its mirror: where branches meet
// Two solutions whose costs differ by less than this (a likelihood ratio of about 7) are
// equally likely; where they lie more than kUndecided_deg apart, no pose is given.
constexpr double kUndecidedCost = 2.0;
constexpr double kUndecided_deg = 10.0;
// The tracker's bias modelled where gravity is given: on the thesis' hover and flips and on a
// real tracker's kind of flight this kept the tilt as good as or better than 0.5 px did.
constexpr double kBiasWithGravity_px = 0.25;

template <typename T>
using Vector3 = Eigen::Matrix<T, 3, 1>;

/// The rotation vector of a unit quaternion given in Eigen's order (x, y, z, w).
template <typename T>
Vector3<T> rotation_log(const Eigen::Quaternion<T>& q) {
  const T ceres_order[4] = {q.w(), q.x(), q.y(), q.z()};
  Vector3<T> angle_axis;
  ceres::QuaternionToAngleAxis(ceres_order, angle_axis.data());
  return angle_axis;
}

/// One LED seen: its residual in (distorted) pixels over the noise, at `offset_s` after its
/// knot (the knot's rates carry the pose there).
struct LedCost {
  Eigen::Vector3d point_body;
  Eigen::Vector2d normalized;  // undistorted
  Eigen::Matrix2d whiten;      // undistorted normalized -> distorted pixels / sigma
  double offset_s;

  template <typename T>
  bool operator()(const T* q, const T* x, const T* w, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    Vector3<T> body = point_body.cast<T>();
    Vector3<T> position(x[0], x[1], x[2]);
    if (offset_s != 0.0) {
      const T dt(offset_s);
      const T turn[3] = {w[0] * dt, w[1] * dt, w[2] * dt};
      Vector3<T> turned;
      ceres::AngleAxisRotatePoint(turn, body.data(), turned.data());
      body = turned;
      for (int i = 0; i < 3; ++i) position[i] += x[3 + i] * dt + T(0.5) * x[6 + i] * dt * dt;
    }
    const Vector3<T> c = rotation * body + position;
    T z = c.z();
    if (z < T(1e-3)) z = T(1e-3);
    const Eigen::Matrix<T, 2, 1> error(c.x() / z - T(normalized.x()),
                                       c.y() / z - T(normalized.y()));
    Eigen::Map<Eigen::Matrix<T, 2, 1>> r(residual);
    r = whiten.cast<T>() * error;
    return true;
  }
};

/// An LED's residual with its tracker's slowly varying bias added (the bias in pixels).
struct BiasedLedCost {
  LedCost led;
  double bias_scale;  // pixels -> the residual's units
  template <typename T>
  bool operator()(const T* q, const T* x, const T* w, const T* bias, T* residual) const {
    led(q, x, w, residual);
    residual[0] += bias[0] * T(bias_scale);
    residual[1] += bias[1] * T(bias_scale);
    return true;
  }
};

/// The bias' first value: zero, up to its sigma.
struct BiasPrior {
  double inverse_sigma;
  template <typename T>
  bool operator()(const T* bias, T* residual) const {
    residual[0] = bias[0] * T(inverse_sigma);
    residual[1] = bias[1] * T(inverse_sigma);
    return true;
  }
};

/// A Gauss-Markov step of the bias: b1 = decay b0, up to the innovation's sigma.
struct BiasStep {
  double decay;
  double inverse_sigma;
  template <typename T>
  bool operator()(const T* b0, const T* b1, T* residual) const {
    residual[0] = (b1[0] - T(decay) * b0[0]) * T(inverse_sigma);
    residual[1] = (b1[1] - T(decay) * b0[1]) * T(inverse_sigma);
    return true;
  }
};

/// Per axis, the whitening of a 2-state (angle, rate) or 3-state (p, v, a) process over dt.
Eigen::Matrix2d rotation_whitening(double density, double dt) {
  Eigen::Matrix2d q;
  q << dt * dt * dt / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt;
  q *= density * density;
  const Eigen::Matrix2d l = q.llt().matrixL();
  return l.inverse();
}
Eigen::Matrix3d translation_whitening(double density, double dt) {
  Eigen::Matrix3d q;
  const double d2 = dt * dt;
  const double d3 = d2 * dt;
  q << d3 * d2 / 20.0, d2 * d2 / 8.0, d3 / 6.0, d2 * d2 / 8.0, d3 / 3.0, d2 / 2.0, d3 / 6.0,
      d2 / 2.0, dt;
  q *= density * density;
  const Eigen::Matrix3d l = q.llt().matrixL();
  return l.inverse();
}

/// White angular acceleration between two knots: R1 = R0 exp(w0 dt) and w1 = w0, each up to
/// the noise.
struct RotationMotionCost {
  double dt;
  Eigen::Matrix2d whiten;    // about the body's x and y axes
  Eigen::Matrix2d whiten_z;  // about its z axis: a quadrotor's heading turns more gently
  template <typename T>
  bool operator()(const T* q0, const T* w0, const T* q1, const T* w1, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> r0(q0);
    const Eigen::Map<const Eigen::Quaternion<T>> r1(q1);
    const Vector3<T> turn = rotation_log<T>(r0.conjugate() * r1);
    for (int i = 0; i < 3; ++i) {
      const Eigen::Matrix2d& m = i == 2 ? whiten_z : whiten;
      const T angle_error = turn[i] - w0[i] * T(dt);
      const T rate_error = w1[i] - w0[i];
      residual[i] = T(m(0, 0)) * angle_error + T(m(0, 1)) * rate_error;
      residual[3 + i] = T(m(1, 0)) * angle_error + T(m(1, 1)) * rate_error;
    }
    return true;
  }
};

/// White jerk between two knots' [p v a].
struct TranslationMotionCost {
  double dt;
  Eigen::Matrix3d whiten;
  template <typename T>
  bool operator()(const T* x0, const T* x1, T* residual) const {
    for (int i = 0; i < 3; ++i) {
      const T p = x1[i] - (x0[i] + x0[3 + i] * T(dt) + T(0.5 * dt * dt) * x0[6 + i]);
      const T v = x1[3 + i] - (x0[3 + i] + x0[6 + i] * T(dt));
      const T a = x1[6 + i] - x0[6 + i];
      for (int j = 0; j < 3; ++j)
        residual[3 * i + j] = T(whiten(j, 0)) * p + T(whiten(j, 1)) * v + T(whiten(j, 2)) * a;
    }
    return true;
  }
};

/// A quadrotor's thrust axis lies along its acceleration minus gravity (either way round: the
/// residual is their cross product, in units of g, so it fades when the drone falls freely).
struct ThrustCost {
  double inverse_sigma;
  template <typename T>
  bool operator()(const T* q, const T* x, const T* gravity, const T* axis, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    const Vector3<T> thrust = rotation * Vector3<T>(axis[0], axis[1], axis[2]);
    const Vector3<T> specific(x[6] / T(kGravity_mps2) - gravity[0],
                              x[7] / T(kGravity_mps2) - gravity[1],
                              x[8] / T(kGravity_mps2) - gravity[2]);
    const Vector3<T> c = thrust.cross(specific);
    for (int i = 0; i < 3; ++i) residual[i] = c[i] * T(inverse_sigma);
    return true;
  }
};

/// LEDs that face away from the camera cannot be seen: a penalty once the layout's normal
/// turns more than ~87 degrees from the line of sight.
struct FacingCost {
  Eigen::Vector3d normal_body;
  Eigen::Vector3d centre_body;
  template <typename T>
  bool operator()(const T* q, const T* x, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    const Vector3<T> normal = rotation * normal_body.cast<T>();
    const Vector3<T> centre = rotation * centre_body.cast<T>() + Vector3<T>(x[0], x[1], x[2]);
    const T facing = -normal.dot(centre) / centre.norm();
    residual[0] = facing < T(kMinFacingCos) ? (T(kMinFacingCos) - facing) * T(20.0) : T(0.0);
    return true;
  }
};

/// One state: a pose, [p v a] and the body-frame rate, at a time.
struct Knot {
  double t_s{0.0};
  double q[4]{0.0, 0.0, 0.0, 1.0};  // camera_from_body, Eigen order
  double x[9]{};
  double w[3]{};
  bool initialised{false};
  bool measured{false};              // its initial pose is the filter's, not filled in
  bool upright{true};                // flying, not flipping: its thrust follows its acceleration
  bool undecided{false};             // a mirror solution fits as well: the window cannot decide
  bool first_rows{false};            // among a stretch's first rows, which a lock-on may misread
  bool last_rows{false};             // ... or its last (kEdge_s, and kEdgeRows at least)
  std::vector<std::size_t> members;  // indices into the body's observations
};

struct BodyObservation {
  std::size_t input{0};  // index into the input
  std::size_t led{0};
  std::int64_t t_us{0};
  Eigen::Vector2d pixel{Eigen::Vector2d::Zero()};
  Eigen::Vector2d normalized{Eigen::Vector2d::Zero()};  // undistorted
  Eigen::Matrix2d whiten{Eigen::Matrix2d::Identity()};
  std::size_t knot{0};
  std::size_t bias_segment{0};  // which piece of its LED's bias
  bool valid{false};            // could be undistorted
  ObservationVerdict verdict{ObservationVerdict::kUsed};
  ceres::ResidualBlockId block{nullptr};
};

RigidTransform knot_pose(const Knot& k) {
  return RigidTransform(Eigen::Quaterniond(k.q[3], k.q[0], k.q[1], k.q[2]),
                        Eigen::Vector3d(k.x[0], k.x[1], k.x[2]));
}

void set_pose(Knot& k, const RigidTransform& pose) {
  const Eigen::Quaterniond& r = pose.rotation();
  k.q[0] = r.x();
  k.q[1] = r.y();
  k.q[2] = r.z();
  k.q[3] = r.w();
  for (int i = 0; i < 3; ++i) k.x[i] = pose.translation()[i];
  k.initialised = true;
}

/// The pose `offset_s` after a knot, carried by its rates.
RigidTransform pose_after(const Knot& k, double offset_s) {
  const RigidTransform at = knot_pose(k);
  if (offset_s == 0.0) return at;
  const Eigen::Vector3d w(k.w[0], k.w[1], k.w[2]);
  Eigen::Vector3d p = at.translation();
  for (int i = 0; i < 3; ++i)
    p[i] += k.x[3 + i] * offset_s + 0.5 * k.x[6 + i] * offset_s * offset_s;
  return RigidTransform(at.rotation() * so3_exp(w * offset_s), p);
}

/// A best-fit plane of the layout: its normal, and whether the LEDs lie nearly in it.
bool layout_plane(const MarkerBody& body, Eigen::Vector3d& normal, Eigen::Vector3d& centre) {
  centre.setZero();
  for (const MarkerLed& led : body.leds) centre += led.position_m;
  centre /= static_cast<double>(body.leds.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const MarkerLed& led : body.leds) {
    const Eigen::Vector3d d = led.position_m - centre;
    scatter += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  normal = solver.eigenvectors().col(0);
  const double thickness = std::sqrt(std::max(solver.eigenvalues()[0], 0.0));
  const double extent = std::sqrt(std::max(solver.eigenvalues()[1], 0.0));
  return thickness < 0.15 * extent;
}

}  // namespace

std::string_view to_string(MotionPrior prior) {
  return prior == MotionPrior::kQuadrotor ? "quadrotor" : "smooth";
}

std::string_view to_string(ObservationVerdict verdict) {
  switch (verdict) {
    case ObservationVerdict::kUsed:
      return "used";
    case ObservationVerdict::kStale:
      return "stale";
    case ObservationVerdict::kSwapped:
      return "swapped";
    case ObservationVerdict::kOutlier:
      return "outlier";
  }
  return "used";
}

PoseSmoother::PoseSmoother(CameraModel camera, MarkerModel model, PoseSmootherConfig config)
    : camera_(std::move(camera)), model_(std::move(model)), config_(std::move(config)) {
  const auto positive = [](double v, const char* key) {
    if (!(v > 0.0)) throw ConfigError(key, "must be > 0");
  };
  positive(config_.pixel_sigma_px, "pixel_sigma_px");
  positive(config_.robust_px, "robust_px");
  positive(config_.reject_px, "reject_px");
  positive(config_.jerk_density, "jerk_density");
  positive(config_.angular_acceleration_density, "angular_acceleration_density");
  positive(config_.thrust_sigma_deg, "thrust_sigma_deg");
  positive(config_.segment_gap_s, "segment_gap_s");
  positive(config_.max_rotation_sigma_deg, "max_rotation_sigma_deg");
  positive(config_.max_position_sigma_m, "max_position_sigma_m");
  positive(config_.gravity_sigma_deg, "gravity_sigma_deg");
  positive(config_.bias_correlation_s, "bias_correlation_s");
  if (config_.bias_sigma_px && !(*config_.bias_sigma_px >= 0.0 && *config_.bias_sigma_px < 1e3))
    throw ConfigError("bias_sigma_px", "must be >= 0");
  if (config_.gravity_camera &&
      !(config_.gravity_camera->allFinite() && config_.gravity_camera->norm() > 1e-9))
    throw ConfigError("gravity_camera", "must be a finite, non-zero direction");
  if (!(config_.knot_s >= 0.0 && config_.knot_s < config_.segment_gap_s))
    throw ConfigError("knot_s", "must be in [0, segment_gap_s)");
  if (config_.max_iterations < 1) throw ConfigError("max_iterations", "must be >= 1");
  if (config_.threads < 1) throw ConfigError("threads", "must be >= 1");
  for (const MarkerBody& body : model_.bodies)
    if (body.leds.size() < 3)
      throw ConfigError("markers", "body '" + body.name + "' has fewer than three markers");
}

namespace {

/// Everything the smoother keeps of one body while it solves it.
class BodySmoother {
 public:
  BodySmoother(const CameraModel& camera, const MarkerModel& model, std::size_t body_index,
               const PoseSmootherConfig& config)
      : camera_(camera),
        body_(model.bodies[body_index]),
        body_index_(body_index),
        config_(config),
        pnp_(camera, model, pnp_config(config)) {
    planar_ = layout_plane(body_, plane_normal_, plane_centre_);
    pixel_sigma_px_ = config.pixel_sigma_px;
    bias_sigma_px_ =
        config.bias_sigma_px.value_or(config.gravity_camera ? kBiasWithGravity_px : 0.0);
  }

  /// Takes the body's observations (indices into the input) and its initial poses by time.
  void load(std::span<const MarkerObservation> input, const std::vector<std::size_t>& indices,
            const std::vector<char>& stale, const std::map<std::int64_t, RigidTransform>& initial) {
    const Eigen::Matrix2d f =
        Eigen::Vector2d(camera_.config().fx_px, camera_.config().fy_px).asDiagonal();
    std::vector<std::ptrdiff_t> last(body_.leds.size(), -1);  // per LED, its latest observation
    for (const std::size_t i : indices) {
      const MarkerObservation& o = input[i];
      const auto led = std::find_if(body_.leds.begin(), body_.leds.end(),
                                    [&](const MarkerLed& l) { return l.id == o.marker; });
      if (led == body_.leds.end()) continue;
      BodyObservation b;
      b.input = i;
      b.led = static_cast<std::size_t>(led - body_.leds.begin());
      b.t_us = o.t_us;
      b.pixel = {o.u_px, o.v_px};
      const std::ptrdiff_t before = last[b.led];
      // A second observation of an LED at one time: the first counts.
      if (before >= 0 && observations_[static_cast<std::size_t>(before)].t_us == o.t_us) continue;
      if (stale[i]) b.verdict = ObservationVerdict::kStale;
      const Eigen::Vector2d distorted = camera_.pixel_to_normalized(b.pixel);
      b.normalized = camera_.undistort_normalized(distorted);
      const Eigen::Vector2d back = camera_.distort_normalized(b.normalized);
      b.valid = (back - distorted).norm() < 1e-6 && b.normalized.allFinite();
      if (b.valid) b.whiten = f * camera_.distortion_jacobian(b.normalized);
      last[b.led] = static_cast<std::ptrdiff_t>(observations_.size());
      observations_.push_back(b);
    }
    // Knots: observations within knot_s share one; stretches break at pauses.
    for (std::size_t j = 0; j < observations_.size(); ++j) {
      const double t_s = static_cast<double>(observations_[j].t_us) * 1e-6;
      if (knots_.empty() || t_s - knots_.back().t_s >= std::max(config_.knot_s, 1e-9)) {
        if (knots_.empty() || t_s - knots_.back().t_s > config_.segment_gap_s)
          stretch_starts_.push_back(knots_.size());
        knots_.push_back({});
        knots_.back().t_s = t_s;
      }
      observations_[j].knot = knots_.size() - 1;
      knots_.back().members.push_back(j);
    }
    stretch_starts_.push_back(knots_.size());
    // A stretch's edges: its first and last kEdge_s, and at least kEdgeRows rows each, so that a
    // pause among a lock-on's few misread rows does not end them.
    for (std::size_t s = 0; s + 1 < stretch_starts_.size(); ++s) {
      const std::size_t begin = stretch_starts_[s];
      const std::size_t end = stretch_starts_[s + 1];
      for (std::size_t k = begin;
           k < end && (k - begin < kEdgeRows || knots_[k].t_s - knots_[begin].t_s < kEdge_s); ++k)
        knots_[k].first_rows = true;
      for (std::size_t k = end;
           k > begin && (end - k < kEdgeRows || knots_[end - 1].t_s - knots_[k - 1].t_s < kEdge_s);
           --k)
        knots_[k - 1].last_rows = true;
    }
    // The bias is constant over pieces of a third of its correlation time; only pieces with
    // observations are kept (a recording with long pauses costs no more), each with how many
    // pieces lie between it and the one before.
    if (!observations_.empty() && bias_sigma_px_ > 0.0) {
      const std::int64_t first_us = observations_.front().t_us;
      const double piece_s = config_.bias_correlation_s / 3.0;
      double previous = -1.0;
      for (BodyObservation& o : observations_) {
        const double piece = std::floor(static_cast<double>(o.t_us - first_us) * 1e-6 / piece_s);
        if (piece != previous) {
          bias_piece_steps_.push_back(previous < 0.0 ? 0.0 : piece - previous);
          previous = piece;
        }
        o.bias_segment = bias_piece_steps_.size() - 1;
      }
      bias_pieces_ = bias_piece_steps_.size();
      bias_px_.assign(bias_pieces_ * body_.leds.size(), {0.0, 0.0});
    }
    for (Knot& k : knots_)
      for (const std::size_t j : k.members) {
        const auto it = initial.find(observations_[j].t_us);
        if (it != initial.end()) {
          set_pose(k, it->second);
          k.measured = true;
          break;
        }
      }
  }

  /// Fills knots the filter left without a pose from their neighbours, smooths the positions
  /// (a Kalman smoother with the white-jerk model gives velocity and acceleration), and takes
  /// rates from differences.
  void initialise() {
    for (std::size_t s = 0; s + 1 < stretch_starts_.size(); ++s) {
      const std::size_t begin = stretch_starts_[s];
      const std::size_t end = stretch_starts_[s + 1];
      std::vector<std::size_t> posed;
      for (std::size_t k = begin; k < end; ++k)
        if (knots_[k].initialised) posed.push_back(k);
      solvable_.push_back(!posed.empty());
      if (posed.empty()) continue;
      std::size_t next = 0;
      for (std::size_t k = begin; k < end; ++k) {
        if (knots_[k].initialised) continue;
        while (next + 1 < posed.size() && posed[next + 1] < k) ++next;
        const std::size_t a = posed[next];
        const std::size_t b = next + 1 < posed.size() ? posed[next + 1] : a;
        if (a > k || a == b) {
          set_pose(knots_[k], knot_pose(knots_[a > k ? a : b]));
        } else {
          const double alpha = (knots_[k].t_s - knots_[a].t_s) / (knots_[b].t_s - knots_[a].t_s);
          set_pose(knots_[k],
                   RigidTransform::interpolate(knot_pose(knots_[a]), knot_pose(knots_[b]), alpha));
        }
        knots_[k].measured = false;
      }
      // A stretch's first rows may be misread (a wrong lock after the gap): where the filter's
      // pose there is far from the one it settles on, they start from that one.
      std::size_t settled = begin;
      while (settled + 1 < end && (knots_[settled].first_rows || !knots_[settled].measured))
        ++settled;
      for (std::size_t k = begin; k < settled; ++k) {
        const RigidTransform edge = knot_pose(knots_[k]);
        const RigidTransform later = knot_pose(knots_[settled]);
        if (rotation_angle_between(edge.rotation(), later.rotation()) > kEdgeTurn_deg * kDegree)
          set_pose(knots_[k], RigidTransform(later.rotation(), edge.translation()));
      }
      smooth_positions(begin, end);
      rates_from_differences(begin, end);
    }
    facing_normal_ = facing_side();
  }

  /// Each knot's angular rate from its poses 30 ms either side, within [begin, end).
  void rates_from_differences(std::size_t begin, std::size_t end) {
    for (std::size_t k = begin; k < end; ++k) {
      std::size_t lo = k;
      std::size_t hi = k;
      while (lo > begin && knots_[k].t_s - knots_[lo].t_s < 0.03) --lo;
      while (hi + 1 < end && knots_[hi].t_s - knots_[k].t_s < 0.03) ++hi;
      if (hi == lo) continue;
      Eigen::Vector3d w =
          so3_log(knot_pose(knots_[lo]).rotation().conjugate() * knot_pose(knots_[hi]).rotation()) /
          (knots_[hi].t_s - knots_[lo].t_s);
      if (w.norm() > 15.0) w *= 15.0 / w.norm();
      for (int i = 0; i < 3; ++i) knots_[k].w[i] = w[i];
    }
  }

  /// Solves the body. For a quadrotor, gravity's sign is not known from the LEDs' side alone
  /// (a body frame may have z up or down): it is the one under which each image's choice of its
  /// two solutions fits better (gravity_sign_evidence). Then the pixel noise is read off the
  /// residuals, observations far off are left out, and the stretch is solved again.
  void solve() {
    if (std::none_of(solvable_.begin(), solvable_.end(), [](bool b) { return b; })) return;
    const bool quadrotor = config_.motion_prior == MotionPrior::kQuadrotor;
    if (quadrotor) {
      const Eigen::Vector3d up = mean_axis();
      up_ = up;
      if (config_.gravity_camera) {
        gravity_ = config_.gravity_camera->normalized();
      } else {
        const double evidence = gravity_sign_evidence(up);
        gravity_ = evidence <= 0.0 ? Eigen::Vector3d(-up) : up;
      }
      gravity_prior_ = gravity_;
      thrust_axis_ = Eigen::Vector3d::UnitZ();
      retilt();
    }
    // A tracker that lost its LEDs may lock on wrongly for a few rows when they come back (all
    // of them off, or labels exchanged: a consistent but wrong pose). The first solve weighs a
    // stretch's first rows less, so its poses follow the rows after them; what they then put
    // far off is left out.
    build(true);
    run();
    reject_far();
    // The pixel noise the residuals show (a tracker's noise, or exact pixels): the LEDs then
    // weigh as much as they deserve against the motion prior.
    const double measured = residual_sigma_px();
    if (measured > 0.0) pixel_sigma_px_ = std::clamp(measured, 0.01, 10.0 * config_.pixel_sigma_px);
    build(false);
    run();
    // Observations far from where the poses put their LEDs are left out, two at a time if
    // exchanging their labels explains them, and the stretch is solved again.
    for (int round = 0; round < 2; ++round) {
      if (reject_far() == 0) break;
      run();
    }
    if (reject_misread_edges() > 0) run();
    if (planar_) try_mirrors();
  }

  /// A small square's pose and its mirror (its depth reversed along the line of sight) give
  /// nearly one image, and where the physics does not hold them apart (a short stretch, a flip)
  /// the solve keeps whichever it started from. Those parts are solved once more from their
  /// mirror poses, and the solution that explains the LEDs and the motion better stays.
  void try_mirrors() {
    for (std::size_t s = 0; s + 1 < stretch_starts_.size(); ++s) {
      if (!solvable_[s]) continue;
      const std::size_t begin = stretch_starts_[s];
      const std::size_t end = stretch_starts_[s + 1];
      if (knots_[end - 1].t_s - knots_[begin].t_s < kShortStretch_s) {
        try_mirror(s, begin, end);
        continue;
      }
      for (std::size_t k = begin; k < end;) {
        if (knots_[k].upright) {
          ++k;
          continue;
        }
        // The flip's knots, and those of another flip starting within two margins.
        std::size_t last = k;
        for (std::size_t next = k + 1;
             next < end && knots_[next].t_s - knots_[last].t_s < 2.0 * kMirrorMargin_s; ++next)
          if (!knots_[next].upright) last = next;
        std::size_t lo = k;
        std::size_t hi = last + 1;
        while (lo > begin && knots_[k].t_s - knots_[lo - 1].t_s < kMirrorMargin_s) --lo;
        while (hi < end && knots_[hi].t_s - knots_[last].t_s < kMirrorMargin_s) ++hi;
        try_mirror(s, lo, hi);
        k = hi;
      }
    }
  }

  /// The pose whose LEDs' image is nearly this one's: the LED plane's depth reversed along the
  /// line of sight (exact under weak perspective).
  [[nodiscard]] RigidTransform mirrored(const RigidTransform& pose) const {
    const Eigen::Vector3d centre = pose * plane_centre_;
    const Eigen::Vector3d sight = centre.normalized();
    const Eigen::Matrix3d depth_flip =
        Eigen::Matrix3d::Identity() - 2.0 * sight * sight.transpose();
    const Eigen::Matrix3d plane_flip =
        Eigen::Matrix3d::Identity() - 2.0 * plane_normal_ * plane_normal_.transpose();
    const Eigen::Quaterniond rotation(
        Eigen::Matrix3d(depth_flip * pose.rotation().toRotationMatrix() * plane_flip));
    return RigidTransform(rotation.normalized(), centre - rotation.normalized() * plane_centre_);
  }

  /// Solves knots [begin, end) again, everything else held, with the part before or after
  /// each split (every kMirrorSplit_s) or all of it starting from its mirror poses: where the
  /// pose crosses the line of sight face-on, the two branches meet and the solve may have
  /// followed the wrong one from there. Keeps the best fit. @return whether a mirror stayed.
  bool try_mirror(std::size_t stretch, std::size_t begin, std::size_t end) {
    // The residuals on those knots, in the order they were built (not by address, which would
    // change a run's sums, and so its poses, from one run to the next).
    const std::less<const void*> before;
    const void* const knots_begin = knots_.data() + begin;
    const void* const knots_end = knots_.data() + end;
    const auto is_free = [&](const double* p) {  // a state of knots [begin, end)
      return !before(p, knots_begin) && before(p, knots_end);
    };
    std::vector<ceres::ResidualBlockId> touching;
    for (std::size_t k = begin; k < end; ++k)
      for (const std::size_t j : knots_[k].members)
        if (observations_[j].block) touching.push_back(observations_[j].block);
    for (const ceres::ResidualBlockId id : prior_blocks_[stretch]) {
      std::vector<double*> parameters;
      problem_->GetParameterBlocksForResidualBlock(id, &parameters);
      if (std::any_of(parameters.begin(), parameters.end(), is_free)) touching.push_back(id);
    }
    // A problem of those residuals alone, sharing the main problem's cost functions.
    ceres::Problem::Options options;
    options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem part(options);
    std::vector<double*> held;
    for (const ceres::ResidualBlockId id : touching) {
      std::vector<double*> parameters;
      problem_->GetParameterBlocksForResidualBlock(id, &parameters);
      for (double* p : parameters) {
        if (part.HasParameterBlock(p)) continue;
        part.AddParameterBlock(p, problem_->ParameterBlockSize(p),
                               const_cast<ceres::Manifold*>(problem_->GetManifold(p)));
        held.push_back(p);
      }
      part.AddResidualBlock(
          const_cast<ceres::CostFunction*>(problem_->GetCostFunctionForResidualBlock(id)),
          const_cast<ceres::LossFunction*>(problem_->GetLossFunctionForResidualBlock(id)),
          parameters);
    }
    for (double* p : held)
      if (!is_free(p)) part.SetParameterBlockConstant(p);
    const auto cost = [&] {
      double c = 0.0;
      part.Evaluate(ceres::Problem::EvaluateOptions(), &c, nullptr, nullptr, nullptr);
      return c;
    };
    const auto first = knots_.begin() + static_cast<std::ptrdiff_t>(begin);
    const auto last = knots_.begin() + static_cast<std::ptrdiff_t>(end);
    // Every solution tried, with its cost; the first is the one the solve gave.
    const std::vector<Knot> kept(first, last);
    std::vector<std::pair<double, std::vector<Knot>>> tried;
    tried.emplace_back(cost(), kept);
    const ceres::Solver::Options solver = solver_options();
    const auto attempt = [&](std::size_t from, std::size_t to) {
      std::copy(kept.begin(), kept.end(), first);
      for (std::size_t k = from; k < to; ++k) set_pose(knots_[k], mirrored(knot_pose(knots_[k])));
      rates_from_differences(begin, end);
      ceres::Solver::Summary summary;
      ceres::Solve(solver, &part, &summary);
      tried.emplace_back(cost(), std::vector<Knot>(first, last));
    };

    // Where the branches meet: the poses nearest their mirrors, face-on to the camera.
    std::vector<double> parting_deg(end - begin);
    for (std::size_t k = begin; k < end; ++k) {
      const RigidTransform pose = knot_pose(knots_[k]);
      parting_deg[k - begin] =
          rotation_angle_between(pose.rotation(), mirrored(pose).rotation()) / kDegree;
    }
    std::vector<std::size_t> splits;
    for (std::size_t k = begin + 1; k + 1 < end; ++k) {
      const double here = parting_deg[k - begin];
      if (here > kBranchesMeet_deg || here > parting_deg[k - begin - 1] ||
          here > parting_deg[k - begin + 1])
        continue;
      if (knots_[k].t_s - knots_[begin].t_s < kMirrorSplit_s ||
          knots_[end - 1].t_s - knots_[k].t_s < kMirrorSplit_s)
        continue;
      if (!splits.empty() && knots_[k].t_s - knots_[splits.back()].t_s < kMirrorSplit_s) continue;
      splits.push_back(k);
    }
    attempt(begin, end);
    for (const std::size_t split : splits) {
      attempt(begin, split);
      attempt(split, end);
    }
    const auto best = std::min_element(
        tried.begin(), tried.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::copy(best->second.begin(), best->second.end(), first);
    // Where a solution that fits about as well puts a pose far from this one, the window cannot
    // tell which it is.
    for (const auto& [other_cost, other] : tried) {
      if (other_cost - best->first > kUndecidedCost) continue;
      for (std::size_t k = begin; k < end; ++k)
        if (rotation_angle_between(knot_pose(knots_[k]).rotation(),
                                   knot_pose(other[k - begin]).rotation()) >
            kUndecided_deg * kDegree)
          knots_[k].undecided = true;
    }
    return best != tried.begin();
  }

  /// Marginal covariances, abstentions and the poses, per observation time.
  void finish(std::vector<PoseEstimate>& poses, std::vector<ObservationVerdict>& verdicts,
              std::vector<double>& distances, SmoothedBody& summary) {
    summary.motion_prior = config_.motion_prior;
    summary.gravity_camera = gravity_.normalized();
    summary.thrust_axis_body = thrust_axis_.normalized();
    summary.pixel_sigma_px = pixel_sigma_px_;
    summary.bias_sigma_px = bias_sigma_px_;
    summary.gravity_given = config_.gravity_camera.has_value();
    std::vector<Eigen::Matrix<double, 6, 6>> covariance(knots_.size(),
                                                        Eigen::Matrix<double, 6, 6>::Zero());
    std::vector<char> posed(knots_.size(), 0);
    for (std::size_t s = 0; s + 1 < stretch_starts_.size(); ++s) {
      if (!solvable_[s] || !problem_) continue;
      ++summary.stretches;
      marginals(s, covariance);
      // Knots before a stretch's first observation fused, or after its last (a misread start
      // left out whole), would be extrapolated through a turn the LEDs never showed: abstained.
      std::size_t first = stretch_starts_[s + 1];
      std::size_t last = stretch_starts_[s];
      for (std::size_t k = stretch_starts_[s]; k < stretch_starts_[s + 1]; ++k)
        if (std::any_of(knots_[k].members.begin(), knots_[k].members.end(),
                        [&](std::size_t j) { return observations_[j].block != nullptr; })) {
          first = std::min(first, k);
          last = k;
        }
      for (std::size_t k = first; k <= last && k < stretch_starts_[s + 1]; ++k) posed[k] = 1;
    }
    double squared_sum = 0.0;
    std::size_t used = 0;
    std::vector<double> pose_rms;
    std::int64_t epoch_us = std::numeric_limits<std::int64_t>::min();
    for (std::size_t j = 0; j < observations_.size(); ++j) {
      BodyObservation& o = observations_[j];
      verdicts[o.input] = o.verdict;
      if (o.verdict == ObservationVerdict::kStale) ++summary.stale;
      if (o.verdict == ObservationVerdict::kSwapped) ++summary.swapped;
      if (o.verdict == ObservationVerdict::kOutlier) ++summary.outliers;
      if (o.t_us == epoch_us) continue;
      epoch_us = o.t_us;
      ++summary.times;
      const Knot& knot = knots_[o.knot];
      if (!posed[o.knot]) {
        ++summary.abstained;
        continue;
      }
      const double offset_s = static_cast<double>(o.t_us) * 1e-6 - knot.t_s;
      const RigidTransform pose = pose_after(knot, offset_s);
      // The observations of this time, and how far each lies from the pose.
      double sum = 0.0;
      int count = 0;
      for (std::size_t i = j; i < observations_.size() && observations_[i].t_us == o.t_us; ++i) {
        const BodyObservation& m = observations_[i];
        const auto pixel = camera_.project(pose * body_.leds[m.led].position_m);
        const double d =
            pixel ? (*pixel - m.pixel).norm() : std::numeric_limits<double>::infinity();
        distances[m.input] = d;
        if (m.verdict != ObservationVerdict::kUsed || !m.valid || !std::isfinite(d)) continue;
        sum += d * d;
        ++count;
      }
      const Eigen::Matrix<double, 6, 6>& c = covariance[o.knot];
      const double position_sigma =
          std::sqrt(std::max(c.topLeftCorner<3, 3>().eigenvalues().real().maxCoeff(), 0.0));
      const double rotation_sigma =
          std::sqrt(std::max(c.bottomRightCorner<3, 3>().eigenvalues().real().maxCoeff(), 0.0));
      const bool faces = !planar_ || facing(pose) >= kMinFacingCos;
      if (!c.allFinite() || knot.undecided || position_sigma > config_.max_position_sigma_m ||
          rotation_sigma > config_.max_rotation_sigma_deg * kDegree || !faces) {
        ++summary.abstained;
        continue;
      }
      PoseEstimate estimate;
      estimate.t_us = o.t_us;
      estimate.body = body_index_;
      estimate.camera_from_body = pose;
      estimate.markers_used = count;
      estimate.reprojection_rms_px = count > 0 ? std::sqrt(sum / count) : 0.0;
      estimate.covariance = c;
      estimate.hypotheses = 1;
      poses.push_back(estimate);
      ++summary.poses;
      if (count > 0) {
        squared_sum += sum;
        used += static_cast<std::size_t>(count);
        if (count >= 3) pose_rms.push_back(estimate.reprojection_rms_px);
      }
    }
    summary.rms_px = used > 0 ? std::sqrt(squared_sum / static_cast<double>(used)) : 0.0;
    if (!pose_rms.empty()) {
      const auto middle = pose_rms.begin() + static_cast<std::ptrdiff_t>(pose_rms.size() / 2);
      std::nth_element(pose_rms.begin(), middle, pose_rms.end());
      summary.median_pose_rms_px = *middle;
    }
  }

 private:
  struct AxisPrior {
    Eigen::Vector3d axis;
    double inverse_sigma;
    template <typename T>
    bool operator()(const T* a, T* residual) const {
      const Vector3<T> c = Vector3<T>(a[0], a[1], a[2]).cross(axis.cast<T>());
      for (int i = 0; i < 3; ++i) residual[i] = c[i] * T(inverse_sigma);
      return true;
    }
  };

  template <typename F>
  void for_each_knot(F&& f) {
    for (std::size_t s = 0; s + 1 < stretch_starts_.size(); ++s)
      if (solvable_[s])
        for (std::size_t k = stretch_starts_[s]; k < stretch_starts_[s + 1]; ++k) f(k);
  }

  [[nodiscard]] double facing(const RigidTransform& pose) const {
    const Eigen::Vector3d normal = pose.rotation() * facing_normal_;
    const Eigen::Vector3d centre = pose * plane_centre_;
    return -normal.dot(centre) / centre.norm();
  }

  /// The side of the layout the LEDs shine from: the one that faced the camera in most of the
  /// initial poses.
  Eigen::Vector3d facing_side() {
    double votes = 0.0;
    for_each_knot([&](std::size_t k) {
      const RigidTransform pose = knot_pose(knots_[k]);
      votes += (pose.rotation() * plane_normal_).dot(pose * plane_centre_) < 0.0 ? 1.0 : -1.0;
    });
    return votes >= 0.0 ? plane_normal_ : Eigen::Vector3d(-plane_normal_);
  }

  /// The body's z axis in the camera frame, averaged over the initial poses.
  Eigen::Vector3d mean_axis() {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for_each_knot(
        [&](std::size_t k) { sum += knot_pose(knots_[k]).rotation() * Eigen::Vector3d::UnitZ(); });
    return sum.norm() > 1e-9 ? Eigen::Vector3d(sum.normalized()) : Eigen::Vector3d::UnitZ();
  }

  /// Position, velocity and acceleration of a stretch from its initial positions: a Kalman
  /// filter and Rauch-Tung-Striebel smoother per axis with the white-jerk model, run twice:
  /// the second time without the positions far from the first's path (a misread start).
  void smooth_positions(std::size_t begin, std::size_t end) {
    constexpr double kPositionSigma_m = 0.03;
    const std::size_t n = end - begin;
    std::vector<Eigen::Vector3d> measured(n);
    std::vector<char> use(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const Knot& k = knots_[begin + i];
      measured[i] = Eigen::Vector3d(k.x[0], k.x[1], k.x[2]);
      use[i] = k.measured ? 1 : 0;
    }
    std::vector<Eigen::Matrix<double, 9, 1>> path(n);
    const auto run = [&] {
      for (int axis = 0; axis < 3; ++axis) {
        using State = Eigen::Vector3d;
        std::vector<State> predicted(n), filtered(n);
        std::vector<Eigen::Matrix3d> predicted_p(n), filtered_p(n), transition(n);
        State s(measured[0][axis], 0.0, 0.0);
        Eigen::Matrix3d p = Eigen::Vector3d(1.0, 1.0, 25.0).asDiagonal();  // knows little yet
        for (std::size_t i = 0; i < n; ++i) {
          transition[i].setIdentity();
          if (i > 0) {
            const double dt = std::max(knots_[begin + i].t_s - knots_[begin + i - 1].t_s, 1e-4);
            transition[i] << 1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0;
            const Eigen::Matrix3d w = translation_whitening(config_.jerk_density, dt);
            s = transition[i] * s;
            p = transition[i] * p * transition[i].transpose() + (w.transpose() * w).inverse();
          }
          predicted[i] = s;
          predicted_p[i] = p;
          if (use[i]) {
            const double variance = p(0, 0) + kPositionSigma_m * kPositionSigma_m;
            const State gain = p.col(0) / variance;
            s += gain * (measured[i][axis] - s[0]);
            p -= gain * p.row(0);
          }
          filtered[i] = s;
          filtered_p[i] = p;
        }
        State smoothed = filtered[n - 1];
        for (std::size_t i = n; i-- > 0;) {
          if (i + 1 < n)
            smoothed = filtered[i] + filtered_p[i] * transition[i + 1].transpose() *
                                         predicted_p[i + 1].inverse() *
                                         (smoothed - predicted[i + 1]);
          for (int d = 0; d < 3; ++d) path[i][3 * d + axis] = smoothed[d];
        }
      }
    };
    run();
    std::vector<double> misses;
    for (std::size_t i = 0; i < n; ++i)
      if (use[i]) misses.push_back((measured[i] - path[i].head<3>()).norm());
    if (!misses.empty()) {
      std::vector<double> sorted = misses;
      std::nth_element(sorted.begin(),
                       sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                       sorted.end());
      const double limit = std::max(5.0 * kPositionSigma_m, 4.0 * sorted[sorted.size() / 2]);
      bool dropped = false;
      for (std::size_t i = 0; i < n; ++i)
        if (use[i] && (measured[i] - path[i].head<3>()).norm() > limit) {
          use[i] = 0;
          dropped = true;
        }
      if (dropped && std::any_of(use.begin(), use.end(), [](char u) { return u != 0; })) run();
    }
    for (std::size_t i = 0; i < n; ++i)
      for (int d = 0; d < 9; ++d) knots_[begin + i].x[d] = path[i][d];
  }

  /// Which way gravity points along `up` (the body's mean z axis): a quadrotor tilts towards
  /// its acceleration, and of a small square's two poses in one image (its pose and its
  /// mirror, IPPE's two solutions) the true one fits a little better. Under each sign, each
  /// image takes the solution nearer the tilt its acceleration asks for; the sign whose choices
  /// fit the images better is the one. @return the fit under gravity = -up minus that under
  /// +up: negative, gravity is -up.
  double gravity_sign_evidence(const Eigen::Vector3d& up) {
    double evidence = 0.0;
    for_each_knot([&](std::size_t k) {
      const Knot& knot = knots_[k];
      const std::vector<PoseEstimate> solutions = frame_solutions(knot);
      if (solutions.size() < 2) return;
      const Eigen::Vector3d a = Eigen::Vector3d(knot.x[6], knot.x[7], knot.x[8]) / kGravity_mps2;
      double fit[2] = {0.0, 0.0};
      for (int sign = 0; sign < 2; ++sign) {
        const Eigen::Vector3d specific = a - (sign == 0 ? Eigen::Vector3d(-up) : up);
        if (specific.norm() < 0.5) return;
        const Eigen::Vector3d u = specific.normalized();
        const auto nearest =
            std::max_element(solutions.begin(), solutions.end(), [&](const auto& x, const auto& y) {
              return std::abs((x.camera_from_body.rotation() * Eigen::Vector3d::UnitZ()).dot(u)) <
                     std::abs((y.camera_from_body.rotation() * Eigen::Vector3d::UnitZ()).dot(u));
            });
        fit[sign] = std::min(nearest->reprojection_rms_px * nearest->reprojection_rms_px, 4.0) *
                    static_cast<double>(nearest->markers_used);
      }
      evidence += fit[0] - fit[1];
    });
    return evidence;
  }

  /// The poses that fit a knot's first image (a coplanar layout's pose and its mirror), best
  /// first; none with fewer than four LEDs.
  std::vector<PoseEstimate> frame_solutions(const Knot& knot) {
    std::vector<MarkerObservation> frame;
    for (const std::size_t j : knot.members) {
      const BodyObservation& o = observations_[j];
      if (o.verdict == ObservationVerdict::kUsed && o.valid &&
          o.t_us == observations_[knot.members.front()].t_us)
        frame.push_back({o.t_us, body_index_, body_.leds[o.led].id, o.pixel.x(), o.pixel.y(), 1.0});
    }
    if (frame.size() < 4) return {};
    return pnp_.solutions(body_index_, frame);
  }

  /// Turns each initial pose, the least way, so that its thrust axis lies along acceleration
  /// minus gravity (where the drone is not falling freely): the filter's tilt is the least
  /// certain part of its poses, and a mirror pose it chose is then undone.
  void retilt() {
    for_each_knot([&](std::size_t k) {
      Knot& knot = knots_[k];
      // A flip's knots (the filter's poses tilting fast) keep their pose and no thrust prior:
      // a flip need not follow a flying drone's physics. A tilt alone does not make a flip (a
      // hard turn, or the filter's mirror pose of one).
      const Eigen::Vector3d rate(knot.w[0], knot.w[1], knot.w[2]);  // body frame
      knot.upright = (rate - rate.dot(thrust_axis_) * thrust_axis_).norm() < kFlipRate_rad_s;
      if (!knot.upright) return;
      const Eigen::Vector3d specific =
          Eigen::Vector3d(knot.x[6], knot.x[7], knot.x[8]) / kGravity_mps2 - gravity_;
      if (specific.norm() < 0.5) return;
      const RigidTransform pose = knot_pose(knot);
      const Eigen::Vector3d axis = pose.rotation() * thrust_axis_;
      // The thrust's direction, on the side of the body's mean z axis (z up or down).
      Eigen::Vector3d target = specific.normalized();
      if (target.dot(up_) < 0.0) target = -target;
      if (axis.dot(target) > std::cos(5.0 * kDegree)) return;
      // Far off, the filter chose the mirror pose: the image's other solution is the one.
      if (axis.dot(target) < std::cos(kMirror_deg * kDegree)) {
        const std::vector<PoseEstimate> solutions = frame_solutions(knot);
        const auto nearest = std::max_element(
            solutions.begin(), solutions.end(), [&](const PoseEstimate& a, const PoseEstimate& b) {
              return (a.camera_from_body.rotation() * thrust_axis_).dot(target) <
                     (b.camera_from_body.rotation() * thrust_axis_).dot(target);
            });
        if (nearest != solutions.end() &&
            (nearest->camera_from_body.rotation() * thrust_axis_).dot(target) > axis.dot(target)) {
          set_pose(knot, RigidTransform(nearest->camera_from_body.rotation(), pose.translation()));
          return;
        }
      }
      const Eigen::Quaterniond turn = Eigen::Quaterniond::FromTwoVectors(axis, target);
      set_pose(knot, RigidTransform(turn * pose.rotation(), pose.translation()));
    });
  }

  /// A new problem: every knot, every observation still used, at the current pixel noise;
  /// with `weak_edges`, a stretch's first rows weigh less.
  void build(bool weak_edges) {
    ceres::Problem::Options problem_options;
    problem_options.enable_fast_removal = true;  // outliers are removed one by one
    problem_ = std::make_unique<ceres::Problem>(problem_options);
    ceres::Problem& problem = *problem_;
    const bool quadrotor = config_.motion_prior == MotionPrior::kQuadrotor;
    prior_blocks_.assign(stretch_starts_.size(), {});
    for_each_knot([&](std::size_t k) {
      Knot& knot = knots_[k];
      problem.AddParameterBlock(knot.q, 4, new ceres::EigenQuaternionManifold);
      problem.AddParameterBlock(knot.x, 9);
      problem.AddParameterBlock(knot.w, 3);
    });
    if (quadrotor) {
      problem.AddParameterBlock(gravity_.data(), 3, new ceres::SphereManifold<3>);
      problem.AddParameterBlock(thrust_axis_.data(), 3, new ceres::SphereManifold<3>);
      // Gravity where the camera's mounting says, or else where the initial poses' mean axis
      // puts it, a few degrees either way (the mirror poses of a small square bias that mean
      // towards the line of sight).
      const double gravity_sigma_deg =
          config_.gravity_camera ? config_.gravity_sigma_deg : kGravitySigma_deg;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AxisPrior, 3, 3>(new AxisPrior{
                                   gravity_prior_, 1.0 / (gravity_sigma_deg * kDegree)}),
                               nullptr, gravity_.data());
      // The thrust axis is the body's z axis up to how the board sits on the drone.
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<AxisPrior, 3, 3>(
              new AxisPrior{Eigen::Vector3d::UnitZ(), 1.0 / (kThrustAxisSigma_deg * kDegree)}),
          nullptr, thrust_axis_.data());
    }
    if (bias_pieces_ > 0) {
      const std::size_t leds = body_.leds.size();
      for (std::size_t piece = 0; piece < bias_pieces_; ++piece) {
        // Pieces are a third of the correlation time.
        const double decay = std::exp(-bias_piece_steps_[piece] / 3.0);
        for (std::size_t led = 0; led < leds; ++led) {
          double* bias = bias_px_[piece * leds + led].data();
          if (piece == 0)
            problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BiasPrior, 2, 2>(
                                         new BiasPrior{1.0 / bias_sigma_px_}),
                                     nullptr, bias);
          else
            problem.AddResidualBlock(
                new ceres::AutoDiffCostFunction<BiasStep, 2, 2, 2>(
                    new BiasStep{decay, 1.0 / (bias_sigma_px_ * std::sqrt(1.0 - decay * decay))}),
                nullptr, bias_px_[(piece - 1) * leds + led].data(), bias);
        }
      }
    }
    for (BodyObservation& o : observations_) o.block = nullptr;
    for (std::size_t s = 0; s + 1 < stretch_starts_.size(); ++s) {
      if (!solvable_[s]) continue;
      for (std::size_t k = stretch_starts_[s]; k < stretch_starts_[s + 1]; ++k) {
        Knot& knot = knots_[k];
        const bool edge = weak_edges && knot.first_rows;
        for (const std::size_t j : knot.members) add_led(j, edge ? kEdgeWeakening : 1.0);
        std::vector<ceres::ResidualBlockId>& priors = prior_blocks_[s];
        if (k + 1 < stretch_starts_[s + 1]) {
          Knot& next = knots_[k + 1];
          const double dt = std::max(next.t_s - knot.t_s, 1e-4);
          priors.push_back(problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<RotationMotionCost, 6, 4, 3, 4, 3>(
                  new RotationMotionCost{
                      dt, rotation_whitening(config_.angular_acceleration_density, dt),
                      rotation_whitening(yaw_density(), dt)}),
              new ceres::CauchyLoss(kTurnRobustness), knot.q, knot.w, next.q, next.w));
          priors.push_back(problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<TranslationMotionCost, 9, 9, 9>(
                  new TranslationMotionCost{dt, translation_whitening(config_.jerk_density, dt)}),
              nullptr, knot.x, next.x));
        }
        if (quadrotor && knot.upright)
          priors.push_back(problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<ThrustCost, 3, 4, 9, 3, 3>(
                  new ThrustCost{1.0 / (config_.thrust_sigma_deg * kDegree)}),
              new ceres::CauchyLoss(2.0), knot.q, knot.x, gravity_.data(), thrust_axis_.data()));
        if (planar_)
          priors.push_back(
              problem.AddResidualBlock(new ceres::AutoDiffCostFunction<FacingCost, 1, 4, 9>(
                                           new FacingCost{facing_normal_, plane_centre_}),
                                       nullptr, knot.q, knot.x));
      }
    }
  }

  void add_led(std::size_t j, double weakening) {
    BodyObservation& o = observations_[j];
    if (!o.valid || o.verdict != ObservationVerdict::kUsed) return;
    Knot& knot = knots_[o.knot];
    const double offset_s = static_cast<double>(o.t_us) * 1e-6 - knot.t_s;
    const double scale = 1.0 / (weakening * pixel_sigma_px_);
    const LedCost led{body_.leds[o.led].position_m, o.normalized, o.whiten * scale, offset_s};
    auto* loss = new ceres::CauchyLoss(std::max(config_.robust_px / pixel_sigma_px_, 1.0));
    if (bias_pieces_ > 0)
      o.block =
          problem_->AddResidualBlock(new ceres::AutoDiffCostFunction<BiasedLedCost, 2, 4, 9, 3, 2>(
                                         new BiasedLedCost{led, scale}),
                                     loss, knot.q, knot.x, knot.w, bias_of(o.bias_segment, o.led));
    else
      o.block = problem_->AddResidualBlock(
          new ceres::AutoDiffCostFunction<LedCost, 2, 4, 9, 3>(new LedCost(led)), loss, knot.q,
          knot.x, knot.w);
  }

  [[nodiscard]] double yaw_density() const {
    return config_.motion_prior == MotionPrior::kQuadrotor ? config_.yaw_acceleration_density
                                                           : config_.angular_acceleration_density;
  }

  /// @return the final cost.
  double run() {
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options(), problem_.get(), &summary);
    return summary.final_cost;
  }

  [[nodiscard]] ceres::Solver::Options solver_options() const {
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    options.max_num_iterations = config_.max_iterations;
    options.num_threads = config_.threads;
    options.function_tolerance = 1e-6;
    options.logging_type = ceres::SILENT;
    return options;
  }

  [[nodiscard]] double* bias_of(std::size_t piece, std::size_t led) {
    return bias_px_[piece * body_.leds.size() + led].data();
  }

  /// How far an observation lies from where the pose (and, unless told not to, the bias) puts
  /// LED `led`.
  [[nodiscard]] double distance_px(const BodyObservation& o, std::size_t led,
                                   bool with_bias = true) const {
    const Knot& knot = knots_[o.knot];
    const RigidTransform pose = pose_after(knot, static_cast<double>(o.t_us) * 1e-6 - knot.t_s);
    const auto pixel = camera_.project(pose * body_.leds[led].position_m);
    if (!pixel) return std::numeric_limits<double>::infinity();
    Eigen::Vector2d biased = *pixel;
    if (with_bias && bias_pieces_ > 0) {
      const auto& b = bias_px_[o.bias_segment * body_.leds.size() + led];
      biased += Eigen::Vector2d(b[0], b[1]);
    }
    return (biased - o.pixel).norm();
  }

  /// The pixel noise of the used observations, from the median of their distances from the
  /// poses (a 2D Gaussian's median distance is 1.1774 sigma): all of it, the bias too, so that
  /// an LED weighs no more for its bias being modelled.
  double residual_sigma_px() const {
    std::vector<double> d;
    for (const BodyObservation& o : observations_)
      if (o.block) d.push_back(distance_px(o, o.led, false));
    if (d.size() < 10) return 0.0;
    const auto middle = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
    std::nth_element(d.begin(), middle, d.end());
    return *middle / 1.1774;
  }

  /// A stretch's first or last rows that the solve turns faster than any drone turns, from
  /// the rest of the stretch: a tracker that locked on with its labels rotated (a consistent
  /// square, turned) or wrongly for a few rows. Their observations are left out.
  /// @return how many.
  std::size_t reject_misread_edges() {
    std::size_t rejected = 0;
    const auto leave_out = [&](std::size_t from, std::size_t to) {  // knots [from, to)
      for (std::size_t k = from; k < to; ++k)
        for (const std::size_t j : knots_[k].members) {
          BodyObservation& o = observations_[j];
          if (!o.block) continue;
          if (o.verdict == ObservationVerdict::kUsed) o.verdict = ObservationVerdict::kOutlier;
          problem_->RemoveResidualBlock(o.block);
          o.block = nullptr;
          ++rejected;
        }
    };
    const auto too_fast = [&](std::size_t a, std::size_t b) {
      const double dt_s = std::max(knots_[b].t_s - knots_[a].t_s, kMinTurnStep_s);
      return rotation_angle_between(knot_pose(knots_[a]).rotation(),
                                    knot_pose(knots_[b]).rotation()) > kMaxTurnRate_rad_s * dt_s;
    };
    for (std::size_t s = 0; s + 1 < stretch_starts_.size(); ++s) {
      if (!solvable_[s]) continue;
      const std::size_t begin = stretch_starts_[s];
      const std::size_t end = stretch_starts_[s + 1];
      for (std::size_t k = begin; k + 1 < end && knots_[k].first_rows; ++k)
        if (too_fast(k, k + 1)) {
          leave_out(begin, k + 1);
          break;
        }
      for (std::size_t k = end - 1; k > begin && knots_[k].last_rows; --k)
        if (too_fast(k - 1, k)) {
          leave_out(k, end);
          break;
        }
    }
    return rejected;
  }

  /// @return how many observations were left out.
  std::size_t reject_far() {
    std::size_t rejected = 0;
    for (std::size_t j = 0; j < observations_.size();) {
      std::size_t end = j;
      while (end < observations_.size() && observations_[end].t_us == observations_[j].t_us) ++end;
      std::vector<std::size_t> far;
      for (std::size_t i = j; i < end; ++i)
        if (observations_[i].block &&
            distance_px(observations_[i], observations_[i].led) > config_.reject_px)
          far.push_back(i);
      // A row with all but one of three or more LEDs far off is a wrong lock: its last one is
      // no more to be trusted than the others. Among a stretch's first rows, where a tracker
      // locks on, half of them far off is enough (a wrong lock's LEDs may land near others').
      std::size_t in_row = 0;
      for (std::size_t i = j; i < end; ++i) in_row += observations_[i].block != nullptr;
      const bool lock_on = knots_[observations_[j].knot].first_rows;
      const bool misread_row =
          in_row >= 3 && (far.size() + 1 >= in_row || (lock_on && 2 * far.size() >= in_row));
      // Two far off that fit each other's LED: their labels were exchanged.
      for (std::size_t a = 0; a < far.size(); ++a)
        for (std::size_t b = a + 1; b < far.size(); ++b) {
          BodyObservation& oa = observations_[far[a]];
          BodyObservation& ob = observations_[far[b]];
          if (oa.verdict != ObservationVerdict::kUsed || ob.verdict != ObservationVerdict::kUsed)
            continue;
          if (distance_px(oa, ob.led) < config_.reject_px &&
              distance_px(ob, oa.led) < config_.reject_px) {
            oa.verdict = ObservationVerdict::kSwapped;
            ob.verdict = ObservationVerdict::kSwapped;
          }
        }
      if (misread_row)
        for (std::size_t i = j; i < end; ++i)
          if (observations_[i].block && std::find(far.begin(), far.end(), i) == far.end())
            far.push_back(i);
      for (const std::size_t i : far) {
        BodyObservation& o = observations_[i];
        if (o.verdict == ObservationVerdict::kUsed) o.verdict = ObservationVerdict::kOutlier;
        problem_->RemoveResidualBlock(o.block);
        o.block = nullptr;
        ++rejected;
      }
      j = end;
    }
    return rejected;
  }

  /// The exact marginal covariance of each knot's pose in a stretch: the chain's information
  /// is block tridiagonal, so a forward and a backward sweep give its diagonal blocks.
  void marginals(std::size_t stretch, std::vector<Eigen::Matrix<double, 6, 6>>& covariance) const {
    const std::size_t begin = stretch_starts_[stretch];
    const std::size_t end = stretch_starts_[stretch + 1];
    ceres::Problem::EvaluateOptions options;
    for (std::size_t k = begin; k < end; ++k)
      for (double* p : {const_cast<double*>(knots_[k].q), const_cast<double*>(knots_[k].x),
                        const_cast<double*>(knots_[k].w)})
        options.parameter_blocks.push_back(p);
    options.residual_blocks = prior_blocks_[stretch];
    for (std::size_t k = begin; k < end; ++k)
      for (const std::size_t j : knots_[k].members)
        if (observations_[j].block) options.residual_blocks.push_back(observations_[j].block);
    ceres::CRSMatrix jacobian;
    problem_->Evaluate(options, nullptr, nullptr, nullptr, &jacobian);
    const std::size_t n = end - begin;
    using Block = Eigen::Matrix<double, kTangent, kTangent>;
    std::vector<Block> diagonal(n, Block::Zero());
    std::vector<Block> upper(n, Block::Zero());  // H(k, k + 1)
    for (int row = 0; row < jacobian.num_rows; ++row) {
      const int from = jacobian.rows[static_cast<std::size_t>(row)];
      const int to = jacobian.rows[static_cast<std::size_t>(row) + 1];
      for (int a = from; a < to; ++a) {
        const int ca = jacobian.cols[static_cast<std::size_t>(a)];
        const double va = jacobian.values[static_cast<std::size_t>(a)];
        const int ka = ca / kTangent;
        for (int b = from; b < to; ++b) {
          const int cb = jacobian.cols[static_cast<std::size_t>(b)];
          const int kb = cb / kTangent;
          const double v = va * jacobian.values[static_cast<std::size_t>(b)];
          if (ka == kb)
            diagonal[static_cast<std::size_t>(ka)](ca % kTangent, cb % kTangent) += v;
          else if (kb == ka + 1)
            upper[static_cast<std::size_t>(ka)](ca % kTangent, cb % kTangent) += v;
        }
      }
    }
    // Forward: Schur complements; backward: the marginals.
    std::vector<Block> schur_inverse(n);
    for (std::size_t k = 0; k < n; ++k) {
      Block schur = diagonal[k] + 1e-12 * Block::Identity();
      if (k > 0) schur -= upper[k - 1].transpose() * schur_inverse[k - 1] * upper[k - 1];
      schur_inverse[k] = schur.ldlt().solve(Block::Identity());
    }
    const auto store = [&](std::size_t k, const Block& m) {
      // Tangent order: rotation (half angles about the camera's axes) 0..2, then [p v a].
      Eigen::Matrix<double, 6, 6> c;
      c.topLeftCorner<3, 3>() = m.block<3, 3>(3, 3);
      c.bottomRightCorner<3, 3>() = 4.0 * m.block<3, 3>(0, 0);
      c.topRightCorner<3, 3>() = 2.0 * m.block<3, 3>(3, 0);
      c.bottomLeftCorner<3, 3>() = c.topRightCorner<3, 3>().transpose();
      covariance[begin + k] = c;
    };
    Block next = schur_inverse[n - 1];
    store(n - 1, next);
    for (std::size_t k = n - 1; k-- > 0;) {
      const Block gain = schur_inverse[k] * upper[k];
      const Block marginal = schur_inverse[k] + gain * next * gain.transpose();
      store(k, marginal);
      next = marginal;
    }
  }

  static PnpConfig pnp_config(const PoseSmootherConfig& config) {
    PnpConfig pnp = config.initial.pnp;
    pnp.max_reprojection_px = std::max(pnp.max_reprojection_px, 4.0 * config.pixel_sigma_px);
    return pnp;
  }

  const CameraModel& camera_;
  const MarkerBody& body_;
  std::size_t body_index_;
  const PoseSmootherConfig& config_;
  PnpSolver pnp_;
  double pixel_sigma_px_{1.0};
  double bias_sigma_px_{0.0};  // the tracker's bias modelled, per LED and axis (0: not)
  bool planar_{false};
  Eigen::Vector3d plane_normal_{Eigen::Vector3d::UnitZ()};
  Eigen::Vector3d plane_centre_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d facing_normal_{Eigen::Vector3d::UnitZ()};
  Eigen::Vector3d gravity_{-Eigen::Vector3d::UnitZ()};
  Eigen::Vector3d gravity_prior_{-Eigen::Vector3d::UnitZ()};
  Eigen::Vector3d up_{Eigen::Vector3d::UnitZ()};  // the body's z axis, averaged over the start
  Eigen::Vector3d thrust_axis_{Eigen::Vector3d::UnitZ()};
  std::vector<BodyObservation> observations_;
  std::size_t bias_pieces_{0};                  // pieces of each LED's bias (0: no bias model)
  std::vector<double> bias_piece_steps_;        // per piece, pieces since the one before
  std::vector<std::array<double, 2>> bias_px_;  // [piece * leds + led]
  std::vector<Knot> knots_;
  std::vector<std::size_t> stretch_starts_;
  std::vector<bool> solvable_;
  std::unique_ptr<ceres::Problem> problem_;
  std::vector<std::vector<ceres::ResidualBlockId>> prior_blocks_;  // per stretch, but the LEDs'
};

/// Observations that repeat, exactly, the value their LED had at its body's time before: a
/// tracker that lost the LED and kept its last value. Values given in whole pixels repeat
/// naturally, so there an exact repeat says nothing.
std::vector<char> find_stale(std::span<const MarkerObservation> observations,
                             const MarkerModel& model, std::size_t bodies) {
  std::vector<char> stale(observations.size(), 0);
  std::size_t whole = 0;
  for (const MarkerObservation& o : observations)
    whole += o.u_px == std::floor(o.u_px) && o.v_px == std::floor(o.v_px);
  if (2 * whole > observations.size()) return stale;
  struct Last {
    std::int64_t t_us;
    double u_px;
    double v_px;
  };
  std::vector<std::map<int, Last>> last(bodies);  // per body and LED id
  std::vector<std::int64_t> epoch(bodies, std::numeric_limits<std::int64_t>::min());
  std::vector<std::int64_t> previous(bodies, std::numeric_limits<std::int64_t>::min());
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const MarkerObservation& o = observations[i];
    if (o.body >= bodies || o.body >= model.bodies.size()) continue;
    if (o.t_us != epoch[o.body]) {
      previous[o.body] = epoch[o.body];
      epoch[o.body] = o.t_us;
    }
    const auto it = last[o.body].find(o.marker);
    if (it != last[o.body].end() && it->second.t_us == previous[o.body] &&
        it->second.u_px == o.u_px && it->second.v_px == o.v_px)
      stale[i] = 1;
    if (it == last[o.body].end() || it->second.t_us != o.t_us)
      last[o.body][o.marker] = {o.t_us, o.u_px, o.v_px};
  }
  return stale;
}

}  // namespace

SmootherResult PoseSmoother::smooth(std::span<const MarkerObservation> observations,
                                    const std::function<void(double)>& progress) const {
  for (std::size_t i = 1; i < observations.size(); ++i)
    if (observations[i].t_us < observations[i - 1].t_us)
      throw ConfigError("observations", "must be in time order");
  SmootherResult result;
  result.verdicts.assign(observations.size(), ObservationVerdict::kUsed);
  result.distances_px.assign(observations.size(), std::numeric_limits<double>::quiet_NaN());
  result.bodies.resize(model_.bodies.size());
  const std::size_t bodies = model_.bodies.size();
  std::vector<std::vector<std::size_t>> indices(bodies);
  for (std::size_t i = 0; i < observations.size(); ++i)
    if (observations[i].body < bodies) indices[observations[i].body].push_back(i);

  const std::vector<char> stale = config_.detect_stale ? find_stale(observations, model_, bodies)
                                                       : std::vector<char>(observations.size(), 0);
  // The forward filter's poses start the smoother, from the observations not repeated stale.
  std::vector<std::map<std::int64_t, RigidTransform>> initial(bodies);
  {
    BodyTracker tracker(camera_, model_, config_.initial);
    HeldObservations held(model_, config_.initial_hold_s);
    std::vector<MarkerObservation> group;
    std::size_t begin = 0;
    while (begin < observations.size()) {
      std::size_t end = begin;
      while (end < observations.size() && observations[end].t_us == observations[begin].t_us) ++end;
      group.clear();
      for (std::size_t i = begin; i < end; ++i)
        if (!stale[i]) group.push_back(observations[i]);
      for (std::size_t b = 0; b < bodies; ++b) {
        if (std::none_of(group.begin(), group.end(),
                         [&](const MarkerObservation& o) { return o.body == b; }))
          continue;
        const auto estimate = tracker.update(b, held.gather(b, group));
        if (estimate) initial[b].emplace(estimate->t_us, estimate->camera_from_body);
      }
      begin = end;
    }
  }
  if (progress) progress(0.1);
  for (std::size_t b = 0; b < bodies; ++b) {
    BodySmoother smoother(camera_, model_, b, config_);
    smoother.load(observations, indices[b], stale, initial[b]);
    smoother.initialise();
    smoother.solve();
    smoother.finish(result.poses, result.verdicts, result.distances_px, result.bodies[b]);
    if (progress) progress(0.1 + 0.9 * static_cast<double>(b + 1) / static_cast<double>(bodies));
  }
  std::stable_sort(result.poses.begin(), result.poses.end(),
                   [](const PoseEstimate& a, const PoseEstimate& b) { return a.t_us < b.t_us; });
  return result;
}

}  // namespace evmocap::pose
