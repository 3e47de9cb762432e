#pragma once

// Overlays on event frames: marker observations as rings, a body's LEDs projected at estimated
// poses as crosses and at true poses as squares, detections as boxes and tracks as boxes with
// their id and trail (evmocap render and evmocap demo).

#include <array>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/image_box.hpp>
#include <evmocap/core/marker_model.hpp>
#include <evmocap/core/trajectory.hpp>
#include <evmocap/eval/event_image.hpp>
#include <optional>
#include <string>
#include <vector>

namespace evmocap::cli {

// A trajectory drawn over the frames: its body's LEDs projected at each frame's time.
struct DrawnTrajectory {
  Trajectory trajectory;
  std::size_t body;
};

// The body a TUM file is of: its name without ".tum", "_camera" and "_truth" (what track and
// simulate write), or the model's only body. @throws ConfigError naming `option`.
std::size_t body_of_file(const std::string& path, const MarkerModel& model,
                         const std::string& option);

// What is drawn over the frames.
struct Overlays {
  std::optional<CameraModel> camera;
  MarkerModel model;
  std::vector<MarkerObservation> observations;  // time-ordered
  std::vector<DrawnTrajectory> poses;
  std::vector<DrawnTrajectory> truths;
  std::vector<ScoredBox> boxes;  // detections (id -1) and tracks, time-ordered
  [[nodiscard]] bool any() const {
    return !observations.empty() || !poses.empty() || !truths.empty() || !boxes.empty();
  }
};

// A colour per track id, told apart from its neighbours: the same in pictures and charts.
std::array<std::uint8_t, 3> track_colour(std::int64_t id);

// Reads a detections.csv, a tracks.csv or true boxes (by the header) for drawing.
// @throws FormatError.
std::vector<ScoredBox> read_boxes_to_draw(const std::string& path);

// Draws the overlays of the window [begin_us, end_us) onto a frame drawn at `scale`.
void draw_overlays(eval::RgbImage& image, const Overlays& o, std::int64_t begin_us,
                   std::int64_t end_us, int scale);

}  // namespace evmocap::cli
