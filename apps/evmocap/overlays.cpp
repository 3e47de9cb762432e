#include "overlays.hpp"

#include <algorithm>
#include <evmocap/core/error.hpp>
#include <evmocap/io/boxes_csv.hpp>
#include <evmocap/io/text_file.hpp>
#include <filesystem>
#include <map>

#include "reporting.hpp"

namespace evmocap::cli {
namespace {

constexpr std::array<std::uint8_t, 3> kObservedColour{255, 230, 40};
constexpr std::array<std::uint8_t, 3> kPoseColour{60, 230, 90};
constexpr std::array<std::uint8_t, 3> kTruthColour{240, 80, 240};
constexpr std::int64_t kTruthBoxId = -2;  // a true box among the boxes drawn

}  // namespace

std::size_t body_of_file(const std::string& path, const MarkerModel& model,
                         const std::string& option) {
  std::string stem = std::filesystem::path(path).stem().string();
  for (const std::string suffix : {"_camera", "_truth"})
    if (stem.size() > suffix.size() && stem.ends_with(suffix))
      stem.resize(stem.size() - suffix.size());
  for (std::size_t b = 0; b < model.bodies.size(); ++b)
    if (file_safe(model.bodies[b].name) == stem) return b;
  if (model.bodies.size() == 1) return 0;
  throw ConfigError(option, "cannot tell which body '" + stem + "' is: name the file <body>.tum",
                    path);
}

std::vector<ScoredBox> read_boxes_to_draw(const std::string& path) {
  const std::string text = io::read_text_file(path);
  std::vector<ScoredBox> boxes;
  if (text.rfind("t_s,id,", 0) == 0) {
    boxes = io::parse_tracks_csv(text, path);
  } else if (text.rfind("t_s,body,", 0) == 0) {
    for (const TruthBox& t : io::parse_truth_boxes_csv(text, path))
      boxes.push_back({t.t_us, t.box, t.visible_fraction, kTruthBoxId});
  } else {
    boxes = io::parse_detections_csv(text, path);
  }
  std::stable_sort(boxes.begin(), boxes.end(),
                   [](const ScoredBox& a, const ScoredBox& b) { return a.t_us < b.t_us; });
  return boxes;
}

std::array<std::uint8_t, 3> track_colour(std::int64_t id) {
  static constexpr std::array<std::uint8_t, 3> kPalette[] = {
      {255, 127, 14},  {44, 160, 44},  {214, 39, 40},  {148, 103, 189}, {31, 119, 180},
      {227, 119, 194}, {188, 189, 34}, {23, 190, 207}, {140, 86, 75},   {250, 250, 120}};
  return kPalette[static_cast<std::size_t>(id % 10 + 10) % 10];
}

namespace {

/// A track's colour; detections are white, true boxes magenta.
std::array<std::uint8_t, 3> colour_of_id(std::int64_t id) {
  if (id == kTruthBoxId) return kTruthColour;
  if (id < 0) return {235, 235, 235};
  return track_colour(id);
}

/// Boxes of the newest time at or before `end_us` (and after `begin_us` - 50 ms), each track's
/// trail of centres over the second before.
void draw_boxes(eval::RgbImage& image, const std::vector<ScoredBox>& boxes, std::int64_t begin_us,
                std::int64_t end_us, int scale) {
  const auto to_picture = [scale](double u) { return u * scale; };
  const auto after_end =
      std::upper_bound(boxes.begin(), boxes.end(), end_us,
                       [](std::int64_t t, const ScoredBox& b) { return t < b.t_us; });
  if (after_end == boxes.begin()) return;
  const std::int64_t shown_us = std::prev(after_end)->t_us;
  if (shown_us < begin_us - 50000) return;
  const auto trail_start =
      std::lower_bound(boxes.begin(), after_end, shown_us - 1000000,
                       [](const ScoredBox& b, std::int64_t t) { return b.t_us < t; });
  std::map<std::int64_t, std::pair<double, double>> last_centre;
  for (auto it = trail_start; it != after_end; ++it) {
    if (it->id < 0) continue;  // detections and true boxes have no trail
    const double x = to_picture(0.5 * (it->box.x_min_px + it->box.x_max_px));
    const double y = to_picture(0.5 * (it->box.y_min_px + it->box.y_max_px));
    const auto before = last_centre.find(it->id);
    if (before != last_centre.end())
      eval::draw_overlay_line(image, before->second.first, before->second.second, x, y,
                              colour_of_id(it->id));
    last_centre[it->id] = {x, y};
  }
  for (auto it = after_end; it != boxes.begin() && std::prev(it)->t_us == shown_us;) {
    --it;
    const auto colour = colour_of_id(it->id);
    eval::draw_overlay_rectangle(image, to_picture(it->box.x_min_px), to_picture(it->box.y_min_px),
                                 to_picture(it->box.x_max_px), to_picture(it->box.y_max_px),
                                 colour);
    if (it->id >= 0)
      eval::draw_label(image, to_picture(it->box.x_min_px), to_picture(it->box.y_min_px) - 3.0,
                       std::to_string(it->id), colour);
  }
}

}  // namespace

void draw_overlays(eval::RgbImage& image, const Overlays& o, std::int64_t begin_us,
                   std::int64_t end_us, int scale) {
  draw_boxes(image, o.boxes, begin_us, end_us, scale);
  const auto to_picture = [scale](double u) { return (u + 0.5) * scale; };
  // The newest observation of each LED in the window.
  std::map<std::pair<std::size_t, int>, const MarkerObservation*> newest;
  const auto first =
      std::lower_bound(o.observations.begin(), o.observations.end(), begin_us,
                       [](const MarkerObservation& ob, std::int64_t t) { return ob.t_us < t; });
  for (auto it = first; it != o.observations.end() && it->t_us < end_us; ++it)
    newest[{it->body, it->marker}] = &*it;
  for (const auto& [key, ob] : newest)
    eval::draw_overlay(image, to_picture(ob->u_px), to_picture(ob->v_px), eval::OverlayShape::kRing,
                       kObservedColour, 3 * scale + 6);
  const double t_s = static_cast<double>(end_us) * 1e-6;
  const auto project_body = [&](const DrawnTrajectory& d, eval::OverlayShape shape,
                                std::array<std::uint8_t, 3> colour) {
    // Only a trajectory with a sample near the window: between two samples across a loss of
    // tracking, interpolation would draw a pose nobody estimated.
    const auto& samples = d.trajectory.samples();
    const double window_s = static_cast<double>(end_us - begin_us) * 1e-6;
    const auto near = std::lower_bound(samples.begin(), samples.end(), t_s - 2.0 * window_s,
                                       [](const StampedPose& p, double t) { return p.t_s < t; });
    if (near == samples.end() || near->t_s > t_s + window_s) return;
    const auto pose = d.trajectory.at(t_s);
    if (!pose) return;
    std::vector<std::optional<Eigen::Vector2d>> pixels;
    for (const MarkerLed& led : o.model.bodies[d.body].leds)
      pixels.push_back(o.camera->project(pose->rotation() * led.position_m + pose->translation()));
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      if (!pixels[i]) continue;
      eval::draw_overlay(image, to_picture(pixels[i]->x()), to_picture(pixels[i]->y()), shape,
                         colour, 2 * scale + 4);
      const auto& next = pixels[(i + 1) % pixels.size()];
      if (next && pixels.size() > 2)
        eval::draw_overlay_line(image, to_picture(pixels[i]->x()), to_picture(pixels[i]->y()),
                                to_picture(next->x()), to_picture(next->y()), colour);
    }
  };
  for (const DrawnTrajectory& d : o.truths)
    project_body(d, eval::OverlayShape::kSquare, kTruthColour);
  for (const DrawnTrajectory& d : o.poses) project_body(d, eval::OverlayShape::kCross, kPoseColour);
  int row = 0;
  if (!o.truths.empty()) eval::draw_legend(image, row++, "ground truth", kTruthColour);
  if (!o.poses.empty()) eval::draw_legend(image, row++, "pose", kPoseColour);
  if (!o.observations.empty()) eval::draw_legend(image, row++, "observed LED", kObservedColour);
}

}  // namespace evmocap::cli
