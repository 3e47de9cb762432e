#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/pose/ippe.hpp>
#include <evmocap/pose/pnp.hpp>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace evmocap::pose {
namespace {

RigidTransform from_opencv(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat rotation_cv;
  cv::Rodrigues(rvec, rotation_cv);
  Eigen::Matrix3d rotation;
  cv::cv2eigen(rotation_cv, rotation);
  return RigidTransform(
      rotation, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

void to_opencv(const RigidTransform& pose, cv::Mat& rvec, cv::Mat& tvec) {
  cv::Mat rotation_cv;
  cv::eigen2cv(pose.rotation_matrix(), rotation_cv);
  cv::Rodrigues(rotation_cv, rvec);
  tvec = (cv::Mat_<double>(3, 1) << pose.translation().x(), pose.translation().y(),
          pose.translation().z());
}

/// Whether `points` lie within `thickness` of their extent from one plane (the square root of
/// the scatter's smallest to largest singular value).
bool is_thin(const std::vector<Eigen::Vector3d>& points, double thickness) {
  if (points.size() < 4) return true;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::Vector3d singular = Eigen::JacobiSVD<Eigen::Matrix3d>(scatter).singularValues();
  return singular[2] <= thickness * thickness * singular[0];
}

bool is_coplanar(const std::vector<MarkerLed>& leds) {
  if (leds.size() < 4) return true;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const MarkerLed& led : leds) mean += led.position_m;
  mean /= static_cast<double>(leds.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const MarkerLed& led : leds)
    scatter += (led.position_m - mean) * (led.position_m - mean).transpose();
  const Eigen::Vector3d singular = Eigen::JacobiSVD<Eigen::Matrix3d>(scatter).singularValues();
  return singular[2] <= 1e-6 * singular[0];
}

/// Levenberg-Marquardt on SE(3) (left perturbation) over normalized image coordinates: a few
/// microseconds for a handful of points, with no allocation.
RigidTransform refine(RigidTransform pose, const std::vector<Eigen::Vector3d>& points,
                      const std::vector<Eigen::Vector2d>& normalized, int iterations) {
  double lambda = 1e-6;
  const auto cost_of = [&](const RigidTransform& candidate) {
    double cost = 0.0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d q = candidate * points[i];
      if (q.z() <= 1e-9) return std::numeric_limits<double>::infinity();
      cost += (q.head<2>() / q.z() - normalized[i]).squaredNorm();
    }
    return cost;
  };
  double cost = cost_of(pose);
  for (int iteration = 0; iteration < iterations; ++iteration) {
    Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d q = pose * points[i];
      const double inv_z = 1.0 / q.z();
      const Eigen::Vector2d r = q.head<2>() * inv_z - normalized[i];
      Eigen::Matrix<double, 2, 3> projection;
      projection << inv_z, 0.0, -q.x() * inv_z * inv_z, 0.0, inv_z, -q.y() * inv_z * inv_z;
      Eigen::Matrix<double, 3, 6> motion;
      motion.leftCols<3>() = Eigen::Matrix3d::Identity();
      motion.rightCols<3>() = -skew(q);
      const Eigen::Matrix<double, 2, 6> j = projection * motion;
      h += j.transpose() * j;
      g += j.transpose() * r;
    }
    Eigen::Matrix<double, 6, 6> damped = h;
    damped.diagonal() *= 1.0 + lambda;
    const Eigen::Matrix<double, 6, 1> step = damped.ldlt().solve(-g);
    const RigidTransform candidate = RigidTransform::exp(step) * pose;
    const double candidate_cost = cost_of(candidate);
    if (candidate_cost < cost) {
      pose = candidate;
      lambda *= 0.1;
      const bool converged = cost - candidate_cost < 1e-14;
      cost = candidate_cost;
      if (converged) break;
    } else {
      lambda *= 10.0;
    }
  }
  return pose;
}

}  // namespace

PnpSolver::PnpSolver(CameraModel camera, MarkerModel model, PnpConfig config)
    : camera_(std::move(camera)), model_(std::move(model)), config_(config) {
  for (const MarkerBody& body : model_.bodies) {
    if (body.leds.size() < 3)
      throw ConfigError("bodies",
                        "body '" + body.name + "' needs at least three markers for a pose");
    coplanar_.push_back(is_coplanar(body.leds));
  }
  previous_.resize(model_.bodies.size());
}

struct PnpSolver::Correspondences {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;       // undistorted, normalized
  std::vector<Eigen::Vector2d> pixels;  // as observed
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> normalized;
  std::int64_t t_us{0};
};

PnpSolver::Correspondences PnpSolver::gather(
    std::size_t body, std::span<const MarkerObservation> observations) const {
  const MarkerBody& model = model_.bodies.at(body);
  Correspondences c;
  const Eigen::Matrix3d k_inverse = camera_.camera_matrix().inverse();
  for (const MarkerObservation& o : observations) {
    if (o.body != body) continue;
    const MarkerLed* led = nullptr;
    for (const MarkerLed& candidate : model.leds)
      if (candidate.id == o.marker) led = &candidate;
    if (led == nullptr) continue;
    const auto undistorted = camera_.undistort_pixel({o.u_px, o.v_px});
    if (!undistorted) continue;
    const Eigen::Vector3d n = k_inverse * Eigen::Vector3d(undistorted->x(), undistorted->y(), 1.0);
    c.object.emplace_back(led->position_m.x(), led->position_m.y(), led->position_m.z());
    c.image.emplace_back(n.x() / n.z(), n.y() / n.z());
    c.pixels.emplace_back(o.u_px, o.v_px);
    c.points.push_back(led->position_m);
    c.normalized.emplace_back(n.x() / n.z(), n.y() / n.z());
    c.t_us = std::max(c.t_us, o.t_us);
  }
  return c;
}

double PnpSolver::rms_px(const RigidTransform& pose, const Correspondences& c) const {
  double sum = 0.0;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    const auto projected = camera_.project(pose * c.points[i]);
    if (!projected) return std::numeric_limits<double>::infinity();
    sum += (*projected - c.pixels[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(c.points.size()));
}

std::vector<PoseEstimate> PnpSolver::global_solutions(std::size_t body, const Correspondences& c,
                                                      const std::optional<RigidTransform>& seed) {
  std::vector<PoseEstimate> scored = all_solutions(body, c, seed);
  const std::size_t n = c.points.size();
  const bool poor = scored.empty() ? std::isfinite(config_.outlier_rms_px)
                                   : scored.front().reprojection_rms_px > config_.outlier_rms_px;
  if (n < 5 || !poor) return scored;
  // One misread LED (another LED's blob, a reflection, a propeller) spoils every fit of all of
  // them: the fits without each one in turn, the best if it is clearly better.
  std::vector<PoseEstimate> best_without_one;
  for (std::size_t skipped = 0; skipped < n; ++skipped) {
    Correspondences rest;
    rest.t_us = c.t_us;
    for (std::size_t i = 0; i < n; ++i) {
      if (i == skipped) continue;
      rest.object.push_back(c.object[i]);
      rest.image.push_back(c.image[i]);
      rest.pixels.push_back(c.pixels[i]);
      rest.points.push_back(c.points[i]);
      rest.normalized.push_back(c.normalized[i]);
    }
    std::vector<PoseEstimate> solutions = all_solutions(body, rest, seed);
    if (!solutions.empty() &&
        (best_without_one.empty() ||
         solutions.front().reprojection_rms_px < best_without_one.front().reprojection_rms_px))
      best_without_one = std::move(solutions);
  }
  if (!best_without_one.empty() && (scored.empty() || best_without_one.front().reprojection_rms_px <
                                                          0.5 * scored.front().reprojection_rms_px))
    return best_without_one;
  return scored;
}

std::vector<PoseEstimate> PnpSolver::all_solutions(std::size_t body, const Correspondences& c,
                                                   const std::optional<RigidTransform>& seed) {
  const std::size_t n = c.points.size();
  const cv::Mat identity = cv::Mat::eye(3, 3, CV_64F);
  const cv::Mat no_distortion;
  std::vector<RigidTransform> candidates;
  const auto add_sqpnp_minima = [&] {
    std::vector<cv::Mat> rvecs;
    std::vector<cv::Mat> tvecs;
    cv::solvePnPGeneric(c.object, c.image, identity, no_distortion, rvecs, tvecs, false,
                        cv::SOLVEPNP_SQPNP);
    for (std::size_t i = 0; i < rvecs.size(); ++i)
      candidates.push_back(from_opencv(rvecs[i], tvecs[i]));
  };
  try {
    // LEDs seen that lie nearly in one plane (four of a body whose fifth is out of view) have a
    // mirror pose that fits almost as well, which a general solver's single minimum hides:
    // IPPE gives both, on the plane that fits them best, and refining moves them off it.
    constexpr double kThinLayout = 0.1;
    if (n >= 4) {
      if (coplanar_[body] || is_thin(c.points, kThinLayout)) {
        if (const auto both = ippe(c.points, c.normalized))
          candidates.assign(both->begin(), both->end());
      }
      if (!coplanar_[body]) add_sqpnp_minima();
    } else if (!seed && model_.bodies[body].leds.size() == 3) {
      // A three-LED layout: SQPnP (OpenCV takes three points only there), its minima for the
      // caller to choose among.
      add_sqpnp_minima();
    } else if (seed) {
      cv::Mat rvec;
      cv::Mat tvec;
      to_opencv(*seed, rvec, tvec);
      if (cv::solvePnP(c.object, c.image, identity, no_distortion, rvec, tvec, true,
                       cv::SOLVEPNP_ITERATIVE))
        candidates.push_back(from_opencv(rvec, tvec));
    }
  } catch (const cv::Exception&) {
    return {};  // degenerate geometry
  }
  // Refine each, score by reprojection error in pixels (through the lens model).
  std::vector<PoseEstimate> scored;
  for (const RigidTransform& candidate : candidates) {
    const RigidTransform refined = refine(candidate, c.points, c.normalized, 10);
    const double rms = rms_px(refined, c);
    if (std::isfinite(rms) && refined.translation().z() > 0.0 && rms <= config_.max_reprojection_px)
      scored.push_back({c.t_us, body, refined, static_cast<int>(n), rms});
  }
  std::sort(scored.begin(), scored.end(), [](const PoseEstimate& a, const PoseEstimate& b) {
    return a.reprojection_rms_px < b.reprojection_rms_px;
  });
  return scored;
}

std::vector<PoseEstimate> PnpSolver::solutions(std::size_t body,
                                               std::span<const MarkerObservation> observations) {
  const Correspondences c = gather(body, observations);
  if (c.points.size() < std::min<std::size_t>(4, model_.bodies.at(body).leds.size())) return {};
  return global_solutions(body, c, std::nullopt);
}

std::optional<PoseEstimate> PnpSolver::solve(std::size_t body,
                                             std::span<const MarkerObservation> observations) {
  const Correspondences c = gather(body, observations);
  const std::size_t n = c.points.size();
  if (n < 3) return std::nullopt;
  std::optional<RigidTransform>& previous = previous_[body];
  constexpr double kDegree = 3.14159265358979323846 / 180.0;
  // Tracking: start from the previous pose. A good fit there needs no global solve.
  if (previous) {
    const RigidTransform tracked = refine(*previous, c.points, c.normalized, 10);
    const double rms = rms_px(tracked, c);
    if (rms <= config_.max_reprojection_px &&
        (n >= 4 || rotation_angle_between(tracked.rotation(), previous->rotation()) <=
                       config_.max_rotation_step_deg * kDegree)) {
      previous = tracked;
      return PoseEstimate{c.t_us, body, tracked, static_cast<int>(n), rms};
    }
  }
  const std::vector<PoseEstimate> scored = global_solutions(body, c, previous);
  if (scored.empty()) return std::nullopt;
  // The best fit; between fits that are both good (IPPE's two-fold ambiguity), the one
  // closest to the previous pose.
  const PoseEstimate* chosen = &scored.front();
  if (previous && scored.size() > 1) {
    double best_angle =
        rotation_angle_between(chosen->camera_from_body.rotation(), previous->rotation());
    for (const PoseEstimate& s : scored) {
      if (s.reprojection_rms_px > std::max(2.0 * scored.front().reprojection_rms_px, 0.5)) continue;
      const double angle =
          rotation_angle_between(s.camera_from_body.rotation(), previous->rotation());
      if (angle < best_angle) {
        best_angle = angle;
        chosen = &s;
      }
    }
  }
  if (n == 3 && previous &&
      rotation_angle_between(chosen->camera_from_body.rotation(), previous->rotation()) >
          config_.max_rotation_step_deg * kDegree)
    return std::nullopt;
  previous = chosen->camera_from_body;
  return *chosen;
}

double reprojection_distance_px(const CameraModel& camera, const MarkerBody& body,
                                const RigidTransform& camera_from_body,
                                const MarkerObservation& observation) {
  const auto led = std::find_if(body.leds.begin(), body.leds.end(),
                                [&](const MarkerLed& l) { return l.id == observation.marker; });
  if (led == body.leds.end()) return std::numeric_limits<double>::infinity();
  const auto pixel = camera.project(camera_from_body * led->position_m);
  if (!pixel) return std::numeric_limits<double>::infinity();
  return std::hypot(pixel->x() - observation.u_px, pixel->y() - observation.v_px);
}

}  // namespace evmocap::pose
