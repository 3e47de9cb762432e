#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <evmocap/core/assignment.hpp>
#include <evmocap/core/error.hpp>
#include <evmocap/mot/kalman_tracker.hpp>
#include <numbers>
#include <string>

namespace evmocap::mot {
namespace {

using Measurement = Eigen::Vector4d;  // cx, cy, w, h
using Matrix4 = Eigen::Matrix4d;

[[nodiscard]] Measurement measure(const ImageBox& b) {
  return {0.5 * (b.x_min_px + b.x_max_px), 0.5 * (b.y_min_px + b.y_max_px), b.x_max_px - b.x_min_px,
          b.y_max_px - b.y_min_px};
}

void require(bool ok, const char* key, const char* message) {
  if (!ok) throw ConfigError(key, message);
}

/// Assignment costs at or above this are pairs outside the gate; inside it every pair costs far
/// less, so the assignment takes as many gated pairs as it can, then the cheapest.
constexpr double kOutsideGate = 2000.0;

/// Two drones whose sizes differ by this share of the larger are told apart by size.
constexpr double kDistinctSize = 0.1;

/// Sizes that fit a box within this (summed log ratios of width and height) fit it alike.
constexpr double kSameFit = 0.2;

/// A drone's image speed where it is not known (at birth), one sigma.
constexpr double kUnknownSpeedSigma = 300.0;
/// ... and where a track is found again after long unseen: less, since its first boxes then are
/// often of a drone partly in view (back over the image's edge), and a detector's boxes of the
/// part it sees jump from side to side (a CNN's by 26 px in one window on arena-6, which read as
/// 1,100 px/s at 300 and started a second track; there 100-250 kept the one, and in the
/// test's sharper jumps 100-200).
constexpr double kFoundAgainSpeedSigma = 200.0;

/// A set-aside track is found again by a would-be birth this many of its box sizes away.
constexpr double kSetAsideReach = 1.5;
constexpr double kNestedShare = 0.6;    // a box this much smaller than another, and
constexpr double kNestedInside = 0.75;  // this much inside it, is a drone under or over it

}  // namespace

KalmanTracker::KalmanTracker(KalmanTrackerConfig config) : config_(config) {
  const auto& c = config_;
  require(c.acceleration_px_per_s2 > 0.0 && std::isfinite(c.acceleration_px_per_s2),
          "acceleration_px_per_s2", "must be finite and above 0");
  require(c.size_rate_px_per_s >= 0.0 && std::isfinite(c.size_rate_px_per_s), "size_rate_px_per_s",
          "must be finite and at least 0");
  require(c.centre_sigma_fraction > 0.0 && c.centre_sigma_fraction < 1.0, "centre_sigma_fraction",
          "must lie in (0, 1)");
  require(c.size_sigma_fraction > 0.0 && c.size_sigma_fraction < 1.0, "size_sigma_fraction",
          "must lie in (0, 1)");
  require(c.gate_chi2 > 0.0 && c.gate_chi2 < 500.0, "gate_chi2", "must lie in (0, 500)");
  require(c.max_position_sigma_boxes > 0.0, "max_position_sigma_boxes", "must be above 0");
  require(c.coast_speed_half_life_s > 0.0, "coast_speed_half_life_s", "must be above 0");
  require(c.confirm_hits >= 1, "confirm_hits", "must be at least 1");
  require(c.history_us >= 0, "history_us", "must be >= 0 (0: none)");
  require(c.tentative_timeout_us >= 0 && c.coast_us >= 0, "coast_us", "must be at least 0");
  require(c.forget_us >= c.coast_us, "forget_us", "must be at least coast_us");
  require(c.min_birth_score >= 0.0 && c.min_birth_score <= 1.0, "min_birth_score",
          "must lie in [0, 1]");
  require(c.birth_overlap_iou >= 0.0 && c.birth_overlap_iou <= 1.0, "birth_overlap_iou",
          "must lie in [0, 1]");
  require(c.ghost_radius_boxes >= 0.0 && c.ghost_angle_deg >= 0.0 && c.still_px >= 0.0,
          "ghost_radius_boxes", "ghost settings must be at least 0");
  require(c.one_drone_after_us >= 0, "one_drone_after_us", "must be at least 0");
  require(c.whole_share > 0.0 && c.whole_share <= 1.0, "whole_share", "must lie in (0, 1]");
  require(c.young_windows >= 0, "young_windows", "must be >= 0 (0: off)");
  require(c.young_one_drone_after_us >= 0, "young_one_drone_after_us", "must be >= 0");
  require(c.stacked_one_drone_after_us >= c.one_drone_after_us, "stacked_one_drone_after_us",
          "must be at least one_drone_after_us");
  require(c.min_in_view >= 0.0 && c.min_in_view <= 1.0, "min_in_view", "must lie in [0, 1]");
}

bool KalmanTracker::off_image(const ImageBox& box) const {
  return in_view(box).area_px2() < config_.min_in_view * box.area_px2();
}

bool KalmanTracker::at_image_edge(const ImageBox& box) const {
  // A drone coming into view: its box is clipped at the edge (or about).
  const double reach_px =
      2.0 + 0.1 * std::max(box.x_max_px - box.x_min_px, box.y_max_px - box.y_min_px);
  const bool near_right =
      config_.sensor.width > 0 && box.x_max_px >= config_.sensor.width - reach_px;
  const bool near_bottom =
      config_.sensor.height > 0 && box.y_max_px >= config_.sensor.height - reach_px;
  return box.x_min_px <= reach_px || box.y_min_px <= reach_px || near_right || near_bottom;
}

ImageBox KalmanTracker::in_view(const ImageBox& box) const {
  constexpr double kUnbounded = 1e300;
  const double width = config_.sensor.width > 0 ? config_.sensor.width : kUnbounded;
  const double height = config_.sensor.height > 0 ? config_.sensor.height : kUnbounded;
  return {std::clamp(box.x_min_px, 0.0, width), std::clamp(box.y_min_px, 0.0, height),
          std::clamp(box.x_max_px, 0.0, width), std::clamp(box.y_max_px, 0.0, height)};
}

ImageBox KalmanTracker::box_of(const State& x) {
  const double w = std::max(1.0, x(4));
  const double h = std::max(1.0, x(5));
  return {x(0) - 0.5 * w, x(1) - 0.5 * h, x(0) + 0.5 * w, x(1) + 0.5 * h};
}

void KalmanTracker::predict(Filter& f, double dt_s) const {
  if (dt_s <= 0.0) return;
  // A track hidden for a crossing keeps its speed; one lost for longer comes to rest.
  if (!f.detected && f.last_seen_us < last_t_us_ - config_.coast_keep_speed_us)
    f.x.segment<2>(2) *= std::exp2(-dt_s / config_.coast_speed_half_life_s);
  Covariance transition = Covariance::Identity();
  transition(0, 2) = dt_s;
  transition(1, 3) = dt_s;
  f.x = transition * f.x;
  Covariance noise = Covariance::Zero();
  const double q = config_.acceleration_px_per_s2 * config_.acceleration_px_per_s2;
  for (int axis = 0; axis < 2; ++axis) {
    noise(axis, axis) = q * std::pow(dt_s, 4) / 4.0;
    noise(axis, axis + 2) = noise(axis + 2, axis) = q * std::pow(dt_s, 3) / 2.0;
    noise(axis + 2, axis + 2) = q * dt_s * dt_s;
  }
  // A drone inside a box it shares keeps its size (its height changes slowly): unseen, the size
  // is what tells it from the others when they part.
  const double size_rate = f.shared_since_us >= 0 ? 0.0 : config_.size_rate_px_per_s;
  noise(4, 4) = noise(5, 5) = size_rate * size_rate * dt_s;
  f.p = transition * f.p * transition.transpose() + noise;
  // A long coast would open the gate over the whole image and take another drone's boxes.
  const double cap_px = config_.max_position_sigma_boxes * std::max(f.x(4), f.x(5));
  for (int axis = 0; axis < 2; ++axis)
    if (f.p(axis, axis) > cap_px * cap_px) {
      const double shrink = cap_px / std::sqrt(f.p(axis, axis));
      f.p.row(axis) *= shrink;
      f.p.col(axis) *= shrink;
    }
}

Eigen::Matrix4d KalmanTracker::measurement_noise(const Eigen::Vector4d& z) const {
  const double centre_sigma = std::max(1.0, config_.centre_sigma_fraction * std::max(z(2), z(3)));
  Matrix4 noise = Matrix4::Zero();
  noise(0, 0) = noise(1, 1) = centre_sigma * centre_sigma;
  noise(2, 2) = std::pow(std::max(1.0, config_.size_sigma_fraction * z(2)), 2);
  noise(3, 3) = std::pow(std::max(1.0, config_.size_sigma_fraction * z(3)), 2);
  return noise;
}

std::pair<double, double> KalmanTracker::gate(const Filter& f, const ImageBox& box) const {
  const Measurement z = measure(box);
  const Matrix4 noise = measurement_noise(z);
  Measurement predicted;
  predicted << f.x(0), f.x(1), f.x(4), f.x(5);
  Matrix4 innovation_cov;
  const int rows[4] = {0, 1, 4, 5};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) innovation_cov(i, j) = f.p(rows[i], rows[j]);
  innovation_cov += noise;
  const Eigen::LDLT<Matrix4> solver(innovation_cov);
  const Measurement y = z - predicted;
  const double distance_sq = y.dot(solver.solve(y));
  if (!(distance_sq <= config_.gate_chi2)) return {-1.0, kOutsideGate};
  // A vague track (long coasting) pays for its width, so a sharp one wins a detection both gate.
  const double vagueness = std::log(innovation_cov.determinant() / noise.determinant());
  return {distance_sq, distance_sq + std::max(0.0, vagueness)};
}

void KalmanTracker::correct(Filter& f, const ScoredBox& detection, std::int64_t t_us) {
  // Found again after long unseen (back over the image's edge elsewhere): where it is now says
  // nothing of how fast it moves, and a jump taken for speed would carry it off.
  if (t_us - f.last_seen_us > config_.coast_keep_speed_us) {
    f.x.segment<2>(2).setZero();
    f.p.middleRows<2>(2).setZero();
    f.p.middleCols<2>(2).setZero();
    f.p(2, 2) = f.p(3, 3) = kFoundAgainSpeedSigma * kFoundAgainSpeedSigma;
  }
  const Measurement z = measure(detection.box);
  const Matrix4 noise = measurement_noise(z);
  Eigen::Matrix<double, 4, 6> observe = Eigen::Matrix<double, 4, 6>::Zero();
  observe(0, 0) = observe(1, 1) = observe(2, 4) = observe(3, 5) = 1.0;
  const Matrix4 innovation_cov = observe * f.p * observe.transpose() + noise;
  const Eigen::Matrix<double, 6, 4> gain = f.p * observe.transpose() * innovation_cov.inverse();
  f.x += gain * (z - observe * f.x);
  f.p = (Covariance::Identity() - gain * observe) * f.p;
  f.p = 0.5 * (f.p + f.p.transpose()).eval();
  ++f.hits;
  ++f.own_windows;
  f.last_detected_us = f.last_seen_us = t_us;
  f.shared_since_us = -1;
  f.score = detection.score;
  f.score_sum += detection.score;
  f.detected = true;
}

void KalmanTracker::assign(const std::vector<std::size_t>& filters,
                           std::span<const ScoredBox> detections,
                           std::vector<char>& detection_taken, std::int64_t t_us) {
  std::vector<std::size_t> open;
  for (std::size_t d = 0; d < detections.size(); ++d)
    if (!detection_taken[d]) open.push_back(d);
  if (filters.empty() || open.empty()) return;
  AssignmentProblem problem;
  problem.rows = filters.size();
  problem.cols = open.size();
  problem.max_cost = kOutsideGate / 2.0;
  problem.cost.reserve(problem.rows * problem.cols);
  for (const std::size_t f : filters) {
    // A drone that left the image comes back over its edge: deep inside, a box is another's.
    const bool left_the_image = off_image(box_of(filters_[f].x));
    for (const std::size_t d : open)
      problem.cost.push_back(left_the_image && !at_image_edge(detections[d].box)
                                 ? kOutsideGate
                                 : gate(filters_[f], detections[d].box).second);
  }
  std::vector<int> assigned = min_cost_assignment(problem);
  part_by_size(filters, open, detections, assigned);
  for (std::size_t row = 0; row < filters.size(); ++row) {
    if (assigned[row] < 0) continue;
    const auto column = static_cast<std::size_t>(assigned[row]);
    const std::size_t d = open[column];
    detection_taken[d] = 1;
    // Drones seen as one box (one passing under another): the box gates another track that
    // took nothing, smaller than the box and overlapping it (not a stale track of drones seen
    // as one, larger than the box). Its edges are the outer drones' edges.
    Filter& filter = filters_[filters[row]];
    std::vector<Filter*> group{&filter};
    for (std::size_t other = 0; other < filters.size(); ++other)
      if (other != row && assigned[other] < 0 && !off_image(box_of(filters_[filters[other]].x)) &&
          ((problem.cost[other * problem.cols + column] < kOutsideGate &&
            fits_in(box_of(filters_[filters[other]].x), detections[d].box)) ||
           mostly_inside(box_of(filters_[filters[other]].x), detections[d].box)))
        group.push_back(&filters_[filters[other]]);
    // A drone the detector keeps a box for inside this one (hidden under or over it): this box
    // still holds that drone's rotors, so it is shared with it.
    for (std::size_t other = 0; other < filters.size(); ++other) {
      if (other == row || assigned[other] < 0) continue;
      const ImageBox& inner = detections[open[static_cast<std::size_t>(assigned[other])]].box;
      if (inner.area_px2() <= kNestedShare * detections[d].box.area_px2() &&
          within(inner, detections[d].box, kNestedInside))
        group.push_back(&filters_[filters[other]]);
    }
    if (group.size() == 1) {
      correct(filter, detections[d], t_us);
      continue;
    }
    ++merged_windows_;
    correct_merged(group, detections[d], t_us);
  }
}

void KalmanTracker::part_by_size(const std::vector<std::size_t>& filters,
                                 const std::vector<std::size_t>& open,
                                 std::span<const ScoredBox> detections,
                                 std::vector<int>& assigned) const {
  // Drones that shared one box part with their places inside it unknown (the box held them at
  // its middle or its edges, in an order their estimates gave): which box each takes is told by
  // their sizes, which the shared box left as they were.
  const auto size_miss = [&](const Filter& f, int column) {
    const Measurement z = measure(detections[open[static_cast<std::size_t>(column)]].box);
    const double dw = (z(2) - f.x(4)) / std::max(1.0, f.x(4));
    const double dh = (z(3) - f.x(5)) / std::max(1.0, f.x(5));
    return dw * dw + dh * dh;
  };
  // The shared box pinned them to places it could not tell: a box is theirs to swap where its
  // centre lies within either's box (the gate, which trusts those places, may not hold it).
  const auto near = [&](const Filter& fa, const Filter& fb, int column) {
    const Measurement z = measure(detections[open[static_cast<std::size_t>(column)]].box);
    const auto inside = [&](const ImageBox& b) {
      return z(0) >= b.x_min_px && z(0) <= b.x_max_px && z(1) >= b.y_min_px && z(1) <= b.y_max_px;
    };
    return inside(box_of(fa.x)) || inside(box_of(fb.x));
  };
  for (std::size_t a = 0; a < filters.size(); ++a)
    for (std::size_t b = a + 1; b < filters.size(); ++b) {
      const Filter& fa = filters_[filters[a]];
      const Filter& fb = filters_[filters[b]];
      if (assigned[a] < 0 || assigned[b] < 0 || fa.shared_since_us < 0 || fb.shared_since_us < 0)
        continue;
      if (intersection_over_union(box_of(fa.x), box_of(fb.x)) <= 0.0) continue;  // other boxes
      const double size_a = std::max(fa.x(4), fa.x(5));
      const double size_b = std::max(fb.x(4), fb.x(5));
      if (std::abs(size_a - size_b) < kDistinctSize * std::max(size_a, size_b)) continue;
      const double kept = size_miss(fa, assigned[a]) + size_miss(fb, assigned[b]);
      const double swapped = size_miss(fa, assigned[b]) + size_miss(fb, assigned[a]);
      if (swapped < 0.5 * kept && near(fa, fb, assigned[a]) && near(fa, fb, assigned[b]))
        std::swap(assigned[a], assigned[b]);
    }
}

bool KalmanTracker::within(const ImageBox& inner, const ImageBox& outer, double fraction) {
  const double shared = intersection_area_px2(inner, outer);
  return shared > 0.0 && shared >= fraction * inner.area_px2();
}

bool KalmanTracker::mostly_inside(const ImageBox& inner, const ImageBox& outer) const {
  return within(inner, outer, config_.merged_inside_fraction);
}

bool KalmanTracker::fits_in(const ImageBox& inner, const ImageBox& outer) {
  return inner.area_px2() < outer.area_px2() && intersection_over_union(inner, outer) > 0.0;
}

void KalmanTracker::correct_merged(const std::vector<Filter*>& group, const ScoredBox& detection,
                                   std::int64_t t_us) {
  const ImageBox& box = detection.box;
  const double low[2] = {box.x_min_px, box.y_min_px};
  const double high[2] = {box.x_max_px, box.y_max_px};
  for (int axis = 0; axis < 2; ++axis) {
    const double extent = high[axis] - low[axis];
    double largest = 0.0;
    for (const Filter* f : group) {
      largest = std::max(largest, f->x(4 + axis));
    }
    if (extent < 1.2 * largest) {
      // Each lies somewhere inside: only one that its motion took out is put back on the edge
      // (a pull to the middle would drag a small drone along with a large one over it).
      for (Filter* f : group) {
        const double half = 0.5 * f->x(4 + axis);
        double inner_low = low[axis] + half;
        double inner_high = high[axis] - half;
        if (inner_low > inner_high) inner_low = inner_high = 0.5 * (low[axis] + high[axis]);
        const double centre = std::clamp(f->x(axis), inner_low, inner_high);
        if (centre != f->x(axis)) correct_position(*f, axis, centre, f->x(4 + axis), 0.0);
      }
      continue;
    }
    // Otherwise the first drone along it holds the low edge and the last the high edge; those
    // between lie somewhere inside.
    std::vector<Filter*> order = group;
    std::sort(order.begin(), order.end(),
              [axis](const Filter* a, const Filter* b) { return a->x(axis) < b->x(axis); });
    for (std::size_t i = 0; i < order.size(); ++i) {
      Filter& f = *order[i];
      const double half = 0.5 * f.x(4 + axis);
      if (i == 0) {
        correct_position(f, axis, low[axis] + half, 2.0 * half, 0.0);
      } else if (i + 1 == order.size()) {
        correct_position(f, axis, high[axis] - half, 2.0 * half, 0.0);
      } else {
        const double inside =
            std::clamp(f.x(axis), low[axis] + half, std::max(low[axis] + half, high[axis] - half));
        correct_position(f, axis, inside, 2.0 * half, 0.5 * std::max(0.0, extent - 2.0 * half));
      }
    }
  }
  // Seen, but not on a box of its own: a track kept up only this way is dropped in time.
  for (Filter* f : group) {
    f->detected = true;
    f->last_seen_us = t_us;
    if (f->shared_since_us < 0) {
      f->shared_since_us = t_us;
      f->stacked = false;
    }
    // About the shared box's size: a whole drone under or over the others, not a piece.
    if (f->x(4) >= config_.whole_share * (high[0] - low[0]) &&
        f->x(5) >= config_.whole_share * (high[1] - low[1]))
      f->stacked = true;
  }
  // Tracks that have shared one box for long are one drone (a drone the detector once saw in
  // pieces), not drones crossing: one keeps its id on the box (below).
  // Tracks that have each been about the shared box's size are drones one over the other:
  // they are joined only after longer.
  // Tracks each seen on a box of its own only briefly are pieces of one new drone.
  const bool stacked =
      std::all_of(group.begin(), group.end(), [](const Filter* f) { return f->stacked; });
  const bool young = std::all_of(group.begin(), group.end(), [&](const Filter* f) {
    return f->own_windows < config_.young_windows;
  });
  const std::int64_t join_after_us = young     ? config_.young_one_drone_after_us
                                     : stacked ? config_.stacked_one_drone_after_us
                                               : config_.one_drone_after_us;
  const bool long_shared = std::all_of(group.begin(), group.end(), [&](const Filter* f) {
    return t_us - f->shared_since_us >= join_after_us;
  });
  if (!long_shared) return;
  // The box goes to the track whose size fits it best (a large drone with a small one under
  // it), the oldest among equals (pieces of one drone); the others are set aside, not dropped:
  // if the box parts again after all (drones, not pieces), the one that comes out is found
  // again under its identity.
  const auto misfit = [&](const Filter* f) {
    return std::abs(std::log(std::max(f->x(4), 1.0) / std::max(high[0] - low[0], 1.0))) +
           std::abs(std::log(std::max(f->x(5), 1.0) / std::max(high[1] - low[1], 1.0)));
  };
  Filter* kept =
      *std::min_element(group.begin(), group.end(), [&](const Filter* a, const Filter* b) {
        const double fit_a = misfit(a);
        const double fit_b = misfit(b);
        if (std::abs(fit_a - fit_b) > kSameFit) return fit_a < fit_b;
        return a->id < b->id;
      });
  for (Filter* f : group)
    if (f != kept) {
      f->set_aside = true;
      f->shared_since_us = -1;
    }
  start(*kept, detection, t_us);
  kept->hits = config_.confirm_hits;
  kept->shared_since_us = -1;
  ++joined_tracks_;
}

void KalmanTracker::take_merged_boxes(std::span<const ScoredBox> detections,
                                      std::vector<char>& detection_taken, std::int64_t t_us) {
  // A box no track took that holds most of two or more believed tracks left without a box (the
  // size gate keeps a box of several drones from any one of them).
  for (std::size_t d = 0; d < detections.size(); ++d) {
    if (detection_taken[d]) continue;
    const ImageBox& box = detections[d].box;
    std::vector<Filter*> group;
    for (Filter& f : filters_)
      if (f.believed && !f.set_aside && !f.detected && !off_image(box_of(f.x)) &&
          mostly_inside(box_of(f.x), box))
        group.push_back(&f);
    if (group.size() < 2) continue;
    ++merged_windows_;
    detection_taken[d] = 1;
    correct_merged(group, detections[d], t_us);
  }
}

void KalmanTracker::take_split_boxes(std::span<const ScoredBox> detections,
                                     std::vector<char>& detection_taken, std::int64_t t_us) {
  // A believed track left without a box whose box now holds two or more smaller boxes no track
  // took was born of several drones seen as one: it keeps its id on the box nearest its centre,
  // anew; the others are born.
  for (Filter& f : filters_) {
    if (!f.believed || f.set_aside || f.detected) continue;
    const ImageBox predicted = box_of(f.x);
    std::vector<std::size_t> inside;
    for (std::size_t d = 0; d < detections.size(); ++d) {
      if (detection_taken[d]) continue;
      const Measurement z = measure(detections[d].box);
      if (z(0) > predicted.x_min_px && z(0) < predicted.x_max_px && z(1) > predicted.y_min_px &&
          z(1) < predicted.y_max_px && detections[d].box.area_px2() < 0.7 * predicted.area_px2())
        inside.push_back(d);
    }
    if (inside.size() < 2) continue;
    std::size_t nearest = inside.front();
    double nearest_distance = 1e300;
    for (const std::size_t d : inside) {
      const double distance = (measure(detections[d].box).head<2>() - f.x.head<2>()).norm();
      if (distance < nearest_distance) {
        nearest = d;
        nearest_distance = distance;
      }
    }
    start(f, detections[nearest], t_us);
    f.hits = config_.confirm_hits;
    ++split_tracks_;
    detection_taken[nearest] = 1;
  }
}

bool KalmanTracker::find_set_aside(const ScoredBox& detection, std::int64_t t_us) {
  // A box that would start a track, within 1.5 box sizes of a track set aside as one drone
  // with another (its speed inside the shared box was a guess), and about as strong as it was:
  // that drone, out of the shared box again.
  const Measurement z = measure(detection.box);
  Filter* nearest = nullptr;
  double nearest_distance = 1e300;
  for (Filter& f : filters_) {
    if (!f.set_aside) continue;
    const double distance = (z.head<2>() - f.x.head<2>()).norm();
    const double mean_score = f.score_sum / std::max(1, f.hits);
    if (distance <= kSetAsideReach * std::max(f.x(4), f.x(5)) &&
        detection.score >= 0.6 * mean_score && distance < nearest_distance) {
      nearest = &f;
      nearest_distance = distance;
    }
  }
  if (nearest == nullptr) return false;
  start(*nearest, detection, t_us);
  nearest->set_aside = false;
  nearest->hits = config_.confirm_hits;
  ++found_set_aside_;
  return true;
}

void KalmanTracker::correct_position(Filter& f, int axis, double centre_px, double size_px,
                                     double slack_px) const {
  const double sigma = std::max(1.0, config_.centre_sigma_fraction * size_px) + slack_px;
  const double innovation_var = f.p(axis, axis) + sigma * sigma;
  const State gain = f.p.col(axis) / innovation_var;
  f.x += gain * (centre_px - f.x(axis));
  f.p -= gain * f.p.row(axis);
  f.p = 0.5 * (f.p + f.p.transpose()).eval();
}

void KalmanTracker::start(Filter& f, const ScoredBox& detection, std::int64_t t_us) const {
  const Measurement z = measure(detection.box);
  f.x << z(0), z(1), 0.0, 0.0, z(2), z(3);
  const Matrix4 noise = measurement_noise(z);
  f.p = Covariance::Zero();
  f.p.diagonal() << noise(0, 0), noise(1, 1), kUnknownSpeedSigma * kUnknownSpeedSigma,
      kUnknownSpeedSigma * kUnknownSpeedSigma, noise(2, 2), noise(3, 3);
  f.hits = 1;
  ++f.own_windows;
  f.last_detected_us = f.last_seen_us = t_us;
  f.score = f.score_sum = detection.score;
  f.detected = true;
}

bool KalmanTracker::is_ghost(const Filter& candidate) const {
  if (candidate.parent_key == 0) return false;
  const auto parent = std::find_if(filters_.begin(), filters_.end(),
                                   [&](const Filter& f) { return f.key == candidate.parent_key; });
  if (parent == filters_.end()) return false;
  const double candidate_mean = candidate.score_sum / std::max(1, candidate.hits);
  const double parent_mean = parent->score_sum / std::max(1, parent->hits);
  if (candidate_mean >= parent_mean) return false;
  // Motion over the last windows, not since birth: a drone flying a loop comes back.
  const std::size_t oldest =
      candidate.trail_size < candidate.trail.size() ? 0 : candidate.trail_next;
  const Filter::TrailPoint& then = candidate.trail[oldest];
  const Eigen::Vector2d moved = candidate.x.head<2>() - Eigen::Vector2d(then.x_px, then.y_px);
  const Eigen::Vector2d parent_moved =
      parent->x.head<2>() - Eigen::Vector2d(then.parent_x_px, then.parent_y_px);
  const double length = moved.norm();
  const double parent_length = parent_moved.norm();
  if (length <= config_.still_px && parent_length <= config_.still_px) return true;
  if (length <= config_.still_px || parent_length <= config_.still_px) return false;
  const double cosine = moved.dot(parent_moved) / (length * parent_length);
  const double ratio = length / parent_length;
  return cosine >= std::cos(config_.ghost_angle_deg * std::numbers::pi / 180.0) && ratio >= 0.2 &&
         ratio <= 1.5;
}

std::span<const Track> KalmanTracker::update(std::int64_t t_us,
                                             std::span<const ScoredBox> detections) {
  if (t_us < last_t_us_)
    throw ConfigError("t_us", "went back from " + std::to_string(last_t_us_) + " to " +
                                  std::to_string(t_us) + " us");
  const double dt_s = last_t_us_ == INT64_MIN ? 0.0 : static_cast<double>(t_us - last_t_us_) * 1e-6;
  for (Filter& f : filters_) predict(f, dt_s);
  last_t_us_ = t_us;
  for (Filter& f : filters_) f.detected = false;

  // Believed tracks first (the most recently detected first among equals), then candidates.
  std::vector<char> taken(detections.size(), 0);
  std::vector<std::size_t> believed;
  std::vector<std::size_t> tentative;
  for (std::size_t i = 0; i < filters_.size(); ++i)
    if (!filters_[i].set_aside) (filters_[i].believed ? believed : tentative).push_back(i);
  assign(believed, detections, taken, t_us);
  take_merged_boxes(detections, taken, t_us);
  take_split_boxes(detections, taken, t_us);
  assign(tentative, detections, taken, t_us);

  // Births: a detection no track took, strong enough, and not on a believed track.
  const std::size_t first_born = filters_.size();
  for (std::size_t d = 0; d < detections.size(); ++d) {
    if (taken[d] || detections[d].score < config_.min_birth_score) continue;
    if (find_set_aside(detections[d], t_us)) continue;
    const ImageBox& box = detections[d].box;
    const bool on_a_track =
        config_.birth_overlap_iou > 0.0 &&
        std::any_of(filters_.begin(), filters_.begin() + static_cast<std::ptrdiff_t>(first_born),
                    [&](const Filter& f) {
                      return f.believed && !f.set_aside &&
                             intersection_over_union(box, box_of(f.x)) >= config_.birth_overlap_iou;
                    });
    if (on_a_track) continue;
    Filter f;
    start(f, detections[d], t_us);
    f.key = next_key_++;
    filters_.push_back(f);
  }
  // Each newborn's parent: the nearest believed track or other newborn, for the ghost test.
  for (std::size_t i = first_born; i < filters_.size(); ++i) {
    Filter& child = filters_[i];
    double parent_distance = 0.0;
    for (const Filter& f : filters_) {
      if (&f == &child || !(f.detected || f.believed)) continue;
      const double distance = (child.x.head<2>() - f.x.head<2>()).norm();
      if (distance <= config_.ghost_radius_boxes * std::max(f.x(4), f.x(5)) &&
          (child.parent_key == 0 || distance < parent_distance)) {
        child.parent_key = f.key;
        parent_distance = distance;
      }
    }
  }

  // Where each candidate and its parent are, for the ghost test; then confirmations, then the
  // tracks that have been missed too long.
  for (Filter& f : filters_) {
    if (f.believed || f.parent_key == 0) continue;
    const auto parent = std::find_if(filters_.begin(), filters_.end(), [&](const Filter& other) {
      return other.key == f.parent_key;
    });
    if (parent == filters_.end()) continue;
    f.trail[f.trail_next] = {f.x(0), f.x(1), parent->x(0), parent->x(1)};
    f.trail_next = (f.trail_next + 1) % f.trail.size();
    f.trail_size = std::min(f.trail_size + 1, f.trail.size());
  }
  confirmed_history_.clear();
  for (Filter& f : filters_) {
    if (f.believed || !f.detected || f.hits < config_.confirm_hits) continue;
    if (is_ghost(f)) {
      ++ghost_windows_;
      continue;
    }
    f.believed = true;
    f.id = next_id_++;
    for (PastTrack& past : f.history) {
      // Missed windows since its last detection may have aged its oldest beyond the span.
      if (t_us - past.t_us > config_.history_us) continue;
      past.track.id = f.id;
      confirmed_history_.push_back(past);
    }
    f.history.clear();
  }
  std::sort(confirmed_history_.begin(), confirmed_history_.end(),
            [](const PastTrack& a, const PastTrack& b) {
              return a.t_us != b.t_us ? a.t_us < b.t_us : a.track.id < b.track.id;
            });
  // The tentative tracks' detections, to be given back if they are confirmed.
  if (config_.history_us > 0)
    for (Filter& f : filters_) {
      if (f.believed || !f.detected) continue;
      std::erase_if(f.history,
                    [&](const PastTrack& past) { return t_us - past.t_us > config_.history_us; });
      Track track;
      track.box = in_view(box_of(f.x));
      track.score = f.score;
      track.state = TrackState::kTentative;
      track.vx_px_per_s = f.x(2);
      track.vy_px_per_s = f.x(3);
      track.last_detected_us = t_us;
      f.history.push_back({t_us, track});
    }
  std::erase_if(filters_, [&](const Filter& f) {
    const std::int64_t missed_us = t_us - f.last_detected_us;
    return f.believed ? missed_us > config_.forget_us : missed_us > config_.tentative_timeout_us;
  });

  reported_.clear();
  for (const Filter& f : filters_) {
    // A track seen in a box it shares (under another drone) is not coasting.
    if (!f.believed || f.set_aside || t_us - f.last_seen_us > config_.coast_us) continue;
    const ImageBox box = box_of(f.x);
    if (!f.detected && off_image(box)) continue;
    Track track;
    track.id = f.id;
    track.box = in_view(box);
    track.score = f.score;
    track.state = f.detected ? TrackState::kConfirmed : TrackState::kCoasting;
    track.vx_px_per_s = f.x(2);
    track.vy_px_per_s = f.x(3);
    track.last_detected_us = f.last_detected_us;
    reported_.push_back(track);
  }
  std::sort(reported_.begin(), reported_.end(),
            [](const Track& a, const Track& b) { return a.id < b.id; });
  return reported_;
}

}  // namespace evmocap::mot
