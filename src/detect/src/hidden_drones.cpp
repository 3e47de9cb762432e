#include <algorithm>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/hidden_drones.hpp>

namespace evmocap::detect {
namespace {

// The rotor detector's figures for the same rules (rotor_detector.cpp says why each), and for
// its known drones' speed and shape (follow_box_speed, about_square).
constexpr double kContinuesIou = 0.3;     // a box this near a known drone's continues it
constexpr std::uint32_t kMinAge = 10;     // a drone with a box of its own this many windows
constexpr double kMaxAspect = 1.5;        // and about square (a drone's box, not two drones')
constexpr double kInside = 0.6;           // is hidden in a box holding this much of its own
constexpr double kRepeatIou = 0.8;        // a kept box this close to another box repeats it
constexpr double kEmergingAspect = 1.25;  // a covering box this long holds it coming out
constexpr double kSpeedGain = 0.15;       // a known drone's speed follows its boxes this fast
constexpr double kSizeGain = 0.3;         // and its size
constexpr double kSameSize = 0.75;        // boxes whose areas differ less than this: one drone's

}  // namespace

bool about_square(const Detection& d) {
  const double w = d.x_max_px - d.x_min_px;
  const double h = d.y_max_px - d.y_min_px;
  return w > 0.0 && h > 0.0 && std::max(w, h) <= kMaxAspect * std::min(w, h);
}

void follow_box_speed(const Detection& before, const Detection& now, double& vx_px_s,
                      double& vy_px_s) {
  const double size_ratio = image_box(now).area_px2() / std::max(1.0, image_box(before).area_px2());
  const double dt_s = static_cast<double>(now.t_us - before.t_us) * 1e-6;
  if (!(dt_s > 0.0 && size_ratio >= kSameSize && size_ratio <= 1.0 / kSameSize)) return;
  const double vx = 0.5 * (now.x_min_px + now.x_max_px - before.x_min_px - before.x_max_px) / dt_s;
  const double vy = 0.5 * (now.y_min_px + now.y_max_px - before.y_min_px - before.y_max_px) / dt_s;
  vx_px_s += kSpeedGain * (vx - vx_px_s);
  vy_px_s += kSpeedGain * (vy - vy_px_s);
}

bool square_at_far_end(Detection& cover, const Detection& kept, double min_aspect) {
  const double w = cover.x_max_px - cover.x_min_px;
  const double h = cover.y_max_px - cover.y_min_px;
  if (std::max(w, h) < min_aspect * std::min(w, h)) return false;
  if (w > h) {
    if (0.5 * (kept.x_min_px + kept.x_max_px) > 0.5 * (cover.x_min_px + cover.x_max_px))
      cover.x_max_px = cover.x_min_px + h;
    else
      cover.x_min_px = cover.x_max_px - h;
  } else {
    if (0.5 * (kept.y_min_px + kept.y_max_px) > 0.5 * (cover.y_min_px + cover.y_max_px))
      cover.y_max_px = cover.y_min_px + w;
    else
      cover.y_min_px = cover.y_max_px - w;
  }
  return true;
}

HiddenDrones::HiddenDrones(HiddenDronesConfig config) : config_(config) {
  if (config_.keep_hidden_us < 0) throw ConfigError("keep_hidden_us", "must be >= 0 (0: off)");
  if (config_.sensor.width == 0 || config_.sensor.height == 0)
    throw ConfigError("sensor", "the sensor's size is not known");
}

Detection HiddenDrones::predicted(const KnownDrone& drone, std::int64_t t_us) const {
  Detection box = drone.box;
  if (drone.hidden_since_us < 0) return box;
  const double dt_s = static_cast<double>(t_us - drone.box.t_us) * 1e-6;
  box.x_min_px += drone.vx_px_s * dt_s;
  box.x_max_px += drone.vx_px_s * dt_s;
  box.y_min_px += drone.vy_px_s * dt_s;
  box.y_max_px += drone.vy_px_s * dt_s;
  return box;
}

void HiddenDrones::update(std::int64_t window_end_us, std::vector<Detection>& boxes) {
  // Each box continues the known drone it overlaps most, best pairs first.
  const std::size_t own_boxes = boxes.size();
  continues_.assign(own_boxes, -1);
  succeeded_.assign(known_.size(), 0);
  std::vector<Detection>& at_now = at_now_;
  at_now.resize(known_.size());
  for (std::size_t k = 0; k < known_.size(); ++k) at_now[k] = predicted(known_[k], window_end_us);
  for (;;) {
    double best = kContinuesIou;
    std::size_t best_box = own_boxes;
    std::size_t best_k = known_.size();
    for (std::size_t i = 0; i < own_boxes; ++i) {
      if (continues_[i] >= 0) continue;
      for (std::size_t k = 0; k < known_.size(); ++k) {
        if (succeeded_[k]) continue;
        const double overlap = intersection_over_union(image_box(boxes[i]), image_box(at_now[k]));
        if (overlap > best) {
          best = overlap;
          best_box = i;
          best_k = k;
        }
      }
    }
    if (best_box == own_boxes) break;
    continues_[best_box] = static_cast<std::int32_t>(best_k);
    succeeded_[best_k] = 1;
  }

  next_known_.clear();
  for (std::size_t i = 0; i < own_boxes; ++i) {
    const Detection& d = boxes[i];
    KnownDrone next{d};
    next.width_px = d.x_max_px - d.x_min_px;
    next.height_px = d.y_max_px - d.y_min_px;
    if (continues_[i] >= 0) {
      const KnownDrone& from = known_[static_cast<std::size_t>(continues_[i])];
      next.age = from.age + 1;
      next.vx_px_s = from.vx_px_s;
      next.vy_px_s = from.vy_px_s;
      next.width_px = from.width_px;
      next.height_px = from.height_px;
      // Its speed and size from boxes touching no other: where two drones' boxes meet, a
      // network's boxes blend.
      const bool alone = std::none_of(
          boxes.begin(), boxes.begin() + static_cast<std::ptrdiff_t>(own_boxes),
          [&](const Detection& other) {
            return &other != &d && intersection_area_px2(image_box(other), image_box(d)) > 0.0;
          });
      if (alone) {
        next.width_px += kSizeGain * (d.x_max_px - d.x_min_px - next.width_px);
        next.height_px += kSizeGain * (d.y_max_px - d.y_min_px - next.height_px);
      }
      if (alone) follow_box_speed(from.box, d, next.vx_px_s, next.vy_px_s);
    }
    next_known_.push_back(next);
  }

  // A drone that had a box of its own and has none now, inside another's box: kept.
  if (config_.keep_hidden_us > 0)
    for (std::size_t k = 0; k < known_.size(); ++k) {
      const KnownDrone& drone = known_[k];
      if (succeeded_[k] || drone.age < kMinAge || !about_square(drone.box)) continue;
      const std::int64_t since = drone.hidden_since_us >= 0 ? drone.hidden_since_us : window_end_us;
      if (window_end_us - since > config_.keep_hidden_us) continue;
      Detection kept = at_now[k];
      kept.t_us = window_end_us;
      {
        // Its size as when it was alone, about its box's centre.
        const double x = 0.5 * (kept.x_min_px + kept.x_max_px);
        const double y = 0.5 * (kept.y_min_px + kept.y_max_px);
        kept.x_min_px = x - 0.5 * drone.width_px;
        kept.x_max_px = x + 0.5 * drone.width_px;
        kept.y_min_px = y - 0.5 * drone.height_px;
        kept.y_max_px = y + 0.5 * drone.height_px;
      }
      kept.x_min_px = std::max(0.0, kept.x_min_px);
      kept.y_min_px = std::max(0.0, kept.y_min_px);
      kept.x_max_px = std::min<double>(config_.sensor.width, kept.x_max_px);
      kept.y_max_px = std::min<double>(config_.sensor.height, kept.y_max_px);
      if (kept.x_max_px - kept.x_min_px < 1.0 || kept.y_max_px - kept.y_min_px < 1.0) continue;
      const ImageBox box = image_box(at_now[k]);
      std::size_t cover = own_boxes;
      double cover_area = kInside * box.area_px2();
      for (std::size_t i = 0; i < own_boxes; ++i) {
        const double shared = intersection_area_px2(box, image_box(boxes[i]));
        if (shared >= cover_area) {
          cover_area = shared;
          cover = i;
        }
      }
      if (cover == own_boxes) continue;
      const bool repeats = std::any_of(boxes.begin(), boxes.end(), [&](const Detection& d) {
        return intersection_over_union(image_box(d), image_box(kept)) > kRepeatIou;
      });
      if (repeats) continue;
      // Hidden in the covering box, it stays inside it.
      {
        const Detection& c = boxes[cover];
        const auto inside = [](double& low, double& high, double cover_low, double cover_high) {
          if (high - low >= cover_high - cover_low) return;
          if (low < cover_low) {
            high += cover_low - low;
            low = cover_low;
          } else if (high > cover_high) {
            low -= high - cover_high;
            high = cover_high;
          }
        };
        inside(kept.x_min_px, kept.x_max_px, c.x_min_px, c.x_max_px);
        inside(kept.y_min_px, kept.y_max_px, c.y_min_px, c.y_max_px);
      }
      // Two drones coming apart: the covering box, longer than wide, is the other one's square
      // at its end away from this one (not where it touches the image's edge: that box is cut).
      Detection& c = boxes[cover];
      const bool cut = c.x_min_px <= 0.5 || c.y_min_px <= 0.5 ||
                       c.x_max_px >= config_.sensor.width - 0.5 ||
                       c.y_max_px >= config_.sensor.height - 0.5;
      if (!cut && square_at_far_end(c, kept, kEmergingAspect)) next_known_[cover].box = c;
      boxes.push_back(kept);
      ++kept_boxes_;
      KnownDrone hidden = drone;
      hidden.hidden_since_us = since;
      next_known_.push_back(hidden);
    }
  known_.swap(next_known_);
}

}  // namespace evmocap::detect
