#include "overlays.hpp"

#include <algorithm>
#include <evmocap/core/error.hpp>
#include <filesystem>
#include <map>

#include "reporting.hpp"

namespace evmocap::cli {
namespace {

constexpr std::array<std::uint8_t, 3> kObservedColour{255, 230, 40};
constexpr std::array<std::uint8_t, 3> kPoseColour{60, 230, 90};
constexpr std::array<std::uint8_t, 3> kTruthColour{240, 80, 240};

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

void draw_overlays(eval::RgbImage& image, const Overlays& o, std::int64_t begin_us,
                   std::int64_t end_us, int scale) {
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
