#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/mot/idtrack.hpp>
#include <nanoflann.hpp>
#include <string>

namespace evmocap::mot {
namespace {

[[nodiscard]] double centre_x(const ImageBox& b) {
  return 0.5 * (b.x_min_px + b.x_max_px);
}
[[nodiscard]] double centre_y(const ImageBox& b) {
  return 0.5 * (b.y_min_px + b.y_max_px);
}

/// The nodes' centres as nanoflann reads a point cloud.
struct NodeCentres {
  const std::vector<Track>* nodes{nullptr};
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return nodes->size(); }
  [[nodiscard]] double kdtree_get_pt(std::size_t index, std::size_t axis) const {
    const ImageBox& b = (*nodes)[index].box;
    return axis == 0 ? centre_x(b) : centre_y(b);
  }
  template <class BoundingBox>
  bool kdtree_get_bbox(BoundingBox& /*unused*/) const {
    return false;
  }
};

using CentreTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, NodeCentres>,
                                        NodeCentres, 2, std::uint32_t>;

}  // namespace

IdTrack::IdTrack(IdTrackConfig config) : config_(config) {
  if (!(config_.chassis_width_px >= 0.0) || !std::isfinite(config_.chassis_width_px))
    throw ConfigError("chassis_width_px", "must be finite and at least 0");
  if (config_.forget_after_us < 0) throw ConfigError("forget_after_us", "must be at least 0");
}

std::span<const Track> IdTrack::update(std::int64_t t_us, std::span<const ScoredBox> detections) {
  if (t_us < last_t_us_)
    throw ConfigError("t_us", "went back from " + std::to_string(last_t_us_) + " to " +
                                  std::to_string(t_us) + " us");
  last_t_us_ = t_us;
  NodeCentres centres{&nodes_};
  // The tree is rebuilt whenever a node moves or is added: a handful of nodes, per window.
  CentreTree tree(2, centres, nanoflann::KDTreeSingleIndexAdaptorParams(4));
  for (const ScoredBox& detection : detections) {
    const double query[2] = {centre_x(detection.box), centre_y(detection.box)};
    std::uint32_t nearest = 0;
    double distance_sq = 0.0;
    const bool found = !nodes_.empty() && tree.knnSearch(query, 1, &nearest, &distance_sq) == 1;
    double sigma_px = config_.chassis_width_px;
    if (found && sigma_px == 0.0) {
      const ImageBox& b = nodes_[nearest].box;
      sigma_px = std::max(b.x_max_px - b.x_min_px, b.y_max_px - b.y_min_px);
    }
    if (found && std::sqrt(distance_sq) <= sigma_px) {
      Track& node = nodes_[nearest];  // same quadrotor rediscovered: overwritten
      const double dt_s = static_cast<double>(t_us - node.last_detected_us) * 1e-6;
      if (dt_s > 0.0) {
        node.vx_px_per_s = (query[0] - centre_x(node.box)) / dt_s;
        node.vy_px_per_s = (query[1] - centre_y(node.box)) / dt_s;
      }
      node.box = detection.box;
      node.score = detection.score;
      node.last_detected_us = t_us;
    } else {  // a new quadrotor discovered
      Track node;
      node.id = next_id_++;
      node.box = detection.box;
      node.score = detection.score;
      node.last_detected_us = t_us;
      nodes_.push_back(node);
    }
    tree.buildIndex();
  }
  if (config_.forget_after_us > 0)
    std::erase_if(nodes_, [&](const Track& node) {
      return t_us - node.last_detected_us > config_.forget_after_us;
    });
  reported_ = nodes_;
  for (Track& track : reported_)
    track.state = track.last_detected_us == t_us ? TrackState::kConfirmed : TrackState::kCoasting;
  return reported_;
}

}  // namespace evmocap::mot
