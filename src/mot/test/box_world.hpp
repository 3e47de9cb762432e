#pragma once

// A generator of detector output for the trackers' tests, independent of the simulator: drones
// as boxes moving on paths in the image, with what detectors and scenes do to them: noisy boxes,
// missed windows, clutter, two drones seen as one box while one passes under the other, a shadow
// or a floor reflection that follows a drone, camera shake, and the true boxes with visibility.

#include <algorithm>
#include <cmath>
#include <evmocap/core/image_box.hpp>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace evmocap::mot::boxworld {

struct Vec2 {
  double x{0.0};
  double y{0.0};
};

struct BoxDrone {
  std::string name;
  std::function<Vec2(double t_s)> centre;
  double size_px{30.0};
  double score{0.95};
  double miss_rate{0.02};  ///< windows it is not detected in
  /// The drone's height order: a higher drone hides a lower one it overlaps.
  int height{0};
};

struct Ghost {
  std::size_t of{0};         ///< the drone it follows
  Vec2 offset_px{0.0, 0.0};  ///< a shadow: a fixed offset
  double reflection{0.0};    ///< a reflection: c + k (p - c) about the image centre, k this
  double score_factor{0.5};
  double size_factor{0.8};
  double detect_rate{0.9};
};

struct BoxWorldConfig {
  double duration_s{10.0};
  double window_s{0.02};
  double width_px{640.0};
  double height_px{480.0};
  std::vector<BoxDrone> drones;
  std::vector<Ghost> ghosts;
  double centre_noise_px{1.0};
  double size_noise_px{1.5};
  double clutter_per_window{0.0};  ///< random false boxes, on average per window
  double shake_px{0.0};            ///< camera shake, a random walk of this step per window
  std::uint64_t seed{1};
};

struct BoxWindow {
  std::int64_t t_us{0};
  std::vector<ScoredBox> detections;
  std::vector<TruthBox> truths;
};

inline ImageBox square(Vec2 c, double size) {
  return {c.x - 0.5 * size, c.y - 0.5 * size, c.x + 0.5 * size, c.y + 0.5 * size};
}

inline double covered_fraction(const ImageBox& a, const ImageBox& cover) {
  const double w = std::min(a.x_max_px, cover.x_max_px) - std::max(a.x_min_px, cover.x_min_px);
  const double h = std::min(a.y_max_px, cover.y_max_px) - std::max(a.y_min_px, cover.y_min_px);
  return w <= 0.0 || h <= 0.0 ? 0.0 : w * h / a.area_px2();
}

inline std::vector<BoxWindow> generate_box_world(const BoxWorldConfig& config) {
  std::mt19937_64 random(config.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<BoxWindow> windows;
  Vec2 shake;
  const auto count = static_cast<int>(std::llround(config.duration_s / config.window_s));
  for (int index = 1; index <= count; ++index) {
    const double t_s = index * config.window_s;
    shake.x += config.shake_px * normal(random);
    shake.y += config.shake_px * normal(random);
    shake.x *= 0.9;  // the camera shakes about its mount
    shake.y *= 0.9;
    BoxWindow window;
    window.t_us = static_cast<std::int64_t>(std::llround(t_s * 1e6));
    std::vector<ImageBox> truth_boxes;
    for (const BoxDrone& d : config.drones) {
      Vec2 c = d.centre(t_s);
      c.x += shake.x;
      c.y += shake.y;
      truth_boxes.push_back(square(c, d.size_px));
    }
    // Visibility: the part of each box a higher drone covers; a drone mostly hidden merges
    // with the one above it into one detection.
    std::vector<double> visible(truth_boxes.size(), 1.0);
    std::vector<int> hidden_under(truth_boxes.size(), -1);
    for (std::size_t i = 0; i < truth_boxes.size(); ++i)
      for (std::size_t j = 0; j < truth_boxes.size(); ++j) {
        if (i == j || config.drones[j].height <= config.drones[i].height) continue;
        const double covered = covered_fraction(truth_boxes[i], truth_boxes[j]);
        if (1.0 - covered < visible[i]) visible[i] = 1.0 - covered;
        if (covered > 0.3) hidden_under[i] = static_cast<int>(j);
      }
    std::vector<ImageBox> merged = truth_boxes;
    for (std::size_t i = 0; i < truth_boxes.size(); ++i) {
      const ImageBox& b = truth_boxes[i];
      const bool inside = b.x_min_px >= 0 && b.y_min_px >= 0 && b.x_max_px <= config.width_px &&
                          b.y_max_px <= config.height_px;
      if (!inside) continue;
      window.truths.push_back({window.t_us, config.drones[i].name, b, visible[i]});
      if (hidden_under[i] >= 0) {
        ImageBox& top = merged[static_cast<std::size_t>(hidden_under[i])];
        top.x_min_px = std::min(top.x_min_px, b.x_min_px);
        top.y_min_px = std::min(top.y_min_px, b.y_min_px);
        top.x_max_px = std::max(top.x_max_px, b.x_max_px);
        top.y_max_px = std::max(top.y_max_px, b.y_max_px);
      }
    }
    const auto noisy = [&](const ImageBox& b, double score) {
      const double cx = 0.5 * (b.x_min_px + b.x_max_px) + config.centre_noise_px * normal(random);
      const double cy = 0.5 * (b.y_min_px + b.y_max_px) + config.centre_noise_px * normal(random);
      const double w =
          std::max(2.0, b.x_max_px - b.x_min_px + config.size_noise_px * normal(random));
      const double h =
          std::max(2.0, b.y_max_px - b.y_min_px + config.size_noise_px * normal(random));
      ImageBox out{cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h};
      out.x_min_px = std::clamp(out.x_min_px, 0.0, config.width_px);
      out.x_max_px = std::clamp(out.x_max_px, 0.0, config.width_px);
      out.y_min_px = std::clamp(out.y_min_px, 0.0, config.height_px);
      out.y_max_px = std::clamp(out.y_max_px, 0.0, config.height_px);
      if (out.area_px2() > 1.0) window.detections.push_back({window.t_us, out, score, -1});
    };
    for (std::size_t i = 0; i < truth_boxes.size(); ++i) {
      if (hidden_under[i] >= 0 || uniform(random) < config.drones[i].miss_rate) continue;
      noisy(merged[i], std::clamp(config.drones[i].score + 0.03 * normal(random), 0.05, 1.0));
    }
    for (const Ghost& g : config.ghosts) {
      if (uniform(random) >= g.detect_rate) continue;
      const ImageBox& b = truth_boxes[g.of];
      Vec2 c{0.5 * (b.x_min_px + b.x_max_px), 0.5 * (b.y_min_px + b.y_max_px)};
      if (g.reflection > 0.0) {
        const Vec2 middle{0.5 * config.width_px, 0.5 * config.height_px};
        c = {middle.x + g.reflection * (c.x - middle.x),
             middle.y + g.reflection * (c.y - middle.y)};
      }
      c.x += g.offset_px.x;
      c.y += g.offset_px.y;
      const double size = g.size_factor * config.drones[g.of].size_px;
      noisy(square(c, size), config.drones[g.of].score * g.score_factor);
    }
    std::poisson_distribution<int> clutter(config.clutter_per_window);
    for (int k = clutter(random); k > 0; --k) {
      const Vec2 c{uniform(random) * config.width_px, uniform(random) * config.height_px};
      noisy(square(c, 10.0 + 20.0 * uniform(random)), 0.1 + 0.4 * uniform(random));
    }
    windows.push_back(std::move(window));
  }
  return windows;
}

/// A straight line from a to b over `period_s`, back and forth.
inline std::function<Vec2(double)> back_and_forth(Vec2 a, Vec2 b, double period_s,
                                                  double phase = 0.0) {
  return [=](double t) {
    const double u = 0.5 - 0.5 * std::cos(2.0 * 3.14159265358979 * (t / period_s + phase));
    return Vec2{a.x + u * (b.x - a.x), a.y + u * (b.y - a.y)};
  };
}

inline std::function<Vec2(double)> circle(Vec2 c, double radius, double period_s,
                                          double phase = 0.0) {
  return [=](double t) {
    const double a = 2.0 * 3.14159265358979 * (t / period_s + phase);
    return Vec2{c.x + radius * std::cos(a), c.y + radius * std::sin(a)};
  };
}

inline std::function<Vec2(double)> still(Vec2 c) {
  return [=](double) { return c; };
}

}  // namespace evmocap::mot::boxworld
