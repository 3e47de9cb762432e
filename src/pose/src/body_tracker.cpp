#include <cmath>
#include <evmocap/pose/body_tracker.hpp>
#include <limits>

namespace evmocap::pose {

BodyTracker::BodyTracker(CameraModel camera, MarkerModel model, BodyTrackerConfig config)
    : camera_(std::move(camera)),
      model_(std::move(model)),
      config_(config),
      pnp_(camera_, model_, config.pnp),
      filters_(model_.bodies.size(), PoseFilter(config.filter)),
      last_accepted_s_(model_.bodies.size(), -std::numeric_limits<double>::infinity()),
      k_inverse_(camera_.camera_matrix().inverse()) {}

std::optional<PoseEstimate> BodyTracker::update(std::size_t body,
                                                std::span<const MarkerObservation> observations) {
  const MarkerBody& model = model_.bodies.at(body);
  std::vector<FilterObservation> seen;
  std::int64_t t_us = std::numeric_limits<std::int64_t>::min();
  for (const MarkerObservation& o : observations) {
    if (o.body != body) continue;
    for (const MarkerLed& led : model.leds) {
      if (led.id != o.marker) continue;
      const auto undistorted = camera_.undistort_pixel({o.u_px, o.v_px});
      if (!undistorted) break;
      const Eigen::Vector3d n =
          k_inverse_ * Eigen::Vector3d(undistorted->x(), undistorted->y(), 1.0);
      seen.push_back({led.position_m, n.head<2>() / n.z()});
      t_us = std::max(t_us, o.t_us);
      break;
    }
  }
  if (seen.empty()) return std::nullopt;
  const double t_s = static_cast<double>(t_us) * 1e-6;
  PoseFilter& filter = filters_[body];
  const bool stale =
      !filter.initialised() || t_s - last_accepted_s_[body] > config_.restart_after_s;
  if (stale) {
    pnp_.reset(body);
    const auto estimate = pnp_.solve(body, observations);
    if (!estimate) return std::nullopt;
    filter.reset(estimate->camera_from_body, t_s);
    last_accepted_s_[body] = t_s;
    return estimate;
  }
  const int used = filter.update(t_s, seen);
  if (used > 0) last_accepted_s_[body] = t_s;
  if (used < config_.min_markers) return std::nullopt;
  double sum = 0.0;
  int projected = 0;
  for (const FilterObservation& o : seen) {
    const Eigen::Vector3d q = filter.pose() * o.point_body;
    const auto pixel = camera_.project(q);
    const auto observed = camera_.project(Eigen::Vector3d(o.normalized.x(), o.normalized.y(), 1.0));
    if (!pixel || !observed) continue;
    sum += (*pixel - *observed).squaredNorm();
    ++projected;
  }
  return PoseEstimate{t_us, body, filter.pose(), used,
                      projected > 0 ? std::sqrt(sum / projected) : 0.0};
}

}  // namespace evmocap::pose
