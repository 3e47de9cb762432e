// evmocap mot EVENTS --camera CAM.yaml --out DIR: detect drones without markers and keep their
// identities; evmocap mot --detections DET.csv --out DIR tracks given boxes.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/boxes_csv.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/mot/box_to_world.hpp>
#include <evmocap/mot/idtrack.hpp>
#include <evmocap/mot/kalman_tracker.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv_line.hpp"
#include "detector_run.hpp"
#include "output_folder.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

namespace fs = std::filesystem;

struct MotArguments {
  DetectorArguments detector;
  std::string detections;
  std::string out;
  std::string tracker{"kalman"};
  double chassis_width_px{0.0};
  std::string scenario;
  double plane_z_m{NAN};
  double drone_width_m{NAN};
  bool live{false};
  bool force{false};
};

std::unique_ptr<mot::MultiTracker> make_tracker(const MotArguments& args, SensorGeometry sensor) {
  if (args.tracker == "kalman") {
    if (args.chassis_width_px != 0.0)
      throw ConfigError("--chassis-width-px", "is IDTrack's; the kalman tracker takes none");
    mot::KalmanTrackerConfig config;
    config.sensor = sensor;
    config.history_us = args.live ? 0 : mot::kOfflineHistory_us;
    return std::make_unique<mot::KalmanTracker>(config);
  }
  if (args.tracker == "idtrack") {
    mot::IdTrackConfig config;
    config.chassis_width_px = args.chassis_width_px;
    try {
      return std::make_unique<mot::IdTrack>(config);
    } catch (const ConfigError& e) {
      throw ConfigError("--chassis-width-px", e.message());
    }
  }
  throw ConfigError("--tracker", "'" + args.tracker + "' is neither kalman nor idtrack");
}

/// The camera's pose for metres: --scenario, or the scenario.yaml the simulator wrote beside the
/// events; the drones' plane or width as given, or else the scenario's drones' width. nullopt
/// when there is no scenario (or its camera moves and nothing was asked).
std::optional<mot::WorldPlacement> placement_of(const MotArguments& args, std::string& source) {
  const bool plane = !std::isnan(args.plane_z_m);
  const bool width = !std::isnan(args.drone_width_m);
  if (plane && width)
    throw ConfigError("--drone-width-m", "give either --plane-z-m or --drone-width-m, not both");
  if (width && !(args.drone_width_m > 0.0 && args.drone_width_m < 10.0))
    throw ConfigError("--drone-width-m", "must lie in (0, 10) m");
  if (plane && !std::isfinite(args.plane_z_m)) throw ConfigError("--plane-z-m", "must be finite");
  fs::path scenario = args.scenario;
  if (scenario.empty() && !args.detector.events.empty()) {
    const fs::path beside = fs::path(args.detector.events).parent_path() / "scenario.yaml";
    if (fs::exists(beside)) scenario = beside;
  }
  if (scenario.empty()) {
    if (plane || width)
      throw ConfigError(plane ? "--plane-z-m" : "--drone-width-m",
                        "needs the camera's pose: give --scenario");
    return std::nullopt;
  }
  const sim::Scenario s = sim::load_scenario(scenario);
  if (s.sensor.carrier) {
    if (!plane && !width) return std::nullopt;
    throw ConfigError("--scenario", "its camera moves (it rides a carrier): no fixed pose",
                      scenario.string());
  }
  source = scenario.string();
  mot::WorldPlacement placement;
  placement.world_from_camera = s.sensor.world_from_camera;
  if (plane) placement.plane_z_m = args.plane_z_m;
  if (width) placement.drone_width_m = args.drone_width_m;
  if (!plane && !width) {
    // The simulator's drones: their width in the image, between the X frame's extent along its
    // arms' diagonal (2 (a / sqrt 2 + r)) and along an arm (2 (a + r)), averaged over the bodies.
    double sum_m = 0.0;
    int frames = 0;
    for (const sim::BodyConfig& body : s.bodies) {
      if (!body.has_frame) continue;
      const double a = body.frame.arm_length_m;
      sum_m += a * (1.0 + 1.0 / std::numbers::sqrt2) + 2.0 * body.frame.propeller_radius_m;
      ++frames;
    }
    if (frames == 0) return std::nullopt;
    placement.drone_width_m = sum_m / frames;
  }
  return placement;
}

class TrackWriter {
 public:
  TrackWriter(const fs::path& path, bool metres) : csv_(path), metres_(metres) {
    csv_.write(std::string("t_s,id,x_min_px,y_min_px,x_max_px,y_max_px,score,state,vx_px_per_s,"
                           "vy_px_per_s") +
               (metres ? ",x_m,y_m,z_m\n" : "\n"));
  }
  /// Holds a row until write_before() passes its time: rows of a window may come late (a
  /// track's tentative windows, once it is confirmed).
  void add(std::int64_t t_us, const mot::Track& t, const std::optional<Eigen::Vector3d>& at) {
    pending_.push_back({t_us, t, at});
  }
  /// Writes the rows held before `t_us` in time order (and by id within a window).
  void write_before(std::int64_t t_us) {
    std::sort(pending_.begin(), pending_.end(), [](const Row& a, const Row& b) {
      return a.t_us != b.t_us ? a.t_us < b.t_us : a.track.id < b.track.id;
    });
    const auto end = std::find_if(pending_.begin(), pending_.end(),
                                  [&](const Row& r) { return r.t_us >= t_us; });
    for (auto r = pending_.begin(); r != end; ++r) write(r->t_us, r->track, r->at);
    pending_.erase(pending_.begin(), end);
  }
  void close() {
    write_before(INT64_MAX);
    csv_.close();
  }
  [[nodiscard]] std::uint64_t rows() const { return rows_; }

 private:
  struct Row {
    std::int64_t t_us;
    mot::Track track;
    std::optional<Eigen::Vector3d> at;
  };

  void write(std::int64_t t_us, const mot::Track& t, const std::optional<Eigen::Vector3d>& at) {
    CsvLine line(csv_);
    line.fixed(static_cast<double>(t_us) * 1e-6, 6)
        .integer(t.id)
        .fixed(t.box.x_min_px, 2)
        .fixed(t.box.y_min_px, 2)
        .fixed(t.box.x_max_px, 2)
        .fixed(t.box.y_max_px, 2)
        .fixed(t.score, 4)
        .text(mot::to_string(t.state))
        .fixed(t.vx_px_per_s, 1)
        .fixed(t.vy_px_per_s, 1);
    if (metres_) {
      if (at) {
        line.fixed(at->x(), 4).fixed(at->y(), 4).fixed(at->z(), 4);
      } else {
        line.text("").text("").text("");
      }
    }
    line.end();
    ++rows_;
  }

  std::vector<Row> pending_;
  io::TextFileWriter csv_;
  bool metres_;
  std::uint64_t rows_{0};
};

/// Clips a box to the sensor, so that a coasting track's prediction never leaves the image.
ImageBox clipped(ImageBox b, SensorGeometry sensor) {
  const auto w = static_cast<double>(sensor.width);
  const auto h = static_cast<double>(sensor.height);
  b.x_min_px = std::clamp(b.x_min_px, 0.0, w);
  b.x_max_px = std::clamp(b.x_max_px, 0.0, w);
  b.y_min_px = std::clamp(b.y_min_px, 0.0, h);
  b.y_max_px = std::clamp(b.y_max_px, 0.0, h);
  return b;
}

/// The image the boxes of a detections file lie in, where no camera says: detectors clip their
/// boxes to the sensor, so a drone that left over the right or bottom edge touched it. Without
/// it a coasting track would be reported beyond the image for as long as it coasts.
SensorGeometry extent_of(std::span<const ScoredBox> boxes) {
  double width = 0.0;
  double height = 0.0;
  for (const ScoredBox& b : boxes) {
    width = std::max(width, b.box.x_max_px);
    height = std::max(height, b.box.y_max_px);
  }
  const auto side = [](double px) {
    return static_cast<std::uint16_t>(std::clamp(std::ceil(px), 0.0, 65535.0));
  };
  return {side(width), side(height)};
}

void run_mot(const MotArguments& args) {
  const bool from_file = !args.detections.empty();
  if (from_file && !args.detector.events.empty())
    throw ConfigError("--detections", "give either EVENTS or --detections, not both");
  if (!from_file && (args.detector.events.empty() || args.detector.camera.empty()))
    throw ConfigError("EVENTS", "give EVENTS and --camera, or --detections");
  const std::int64_t window_us = window_us_of(args.detector.window_ms);
  std::string placement_source;
  const std::optional<mot::WorldPlacement> placement = placement_of(args, placement_source);
  std::optional<CameraModel> camera;
  if (!args.detector.camera.empty()) camera = io::read_camera_yaml(args.detector.camera);
  if (placement && !camera)
    throw ConfigError("--camera", "metres (--plane-z-m, --drone-width-m) need the camera");

  std::vector<ScoredBox> given;
  std::unique_ptr<DetectorRun> detection;
  if (from_file) {
    given = io::read_detections_csv(args.detections);
    std::stable_sort(given.begin(), given.end(),
                     [](const ScoredBox& a, const ScoredBox& b) { return a.t_us < b.t_us; });
  } else {
    detection = std::make_unique<DetectorRun>(args.detector);
  }
  SensorGeometry sensor{};
  if (detection) {
    sensor = detection->sensor();
  } else if (camera) {
    sensor = {static_cast<std::uint16_t>(camera->config().width_px),
              static_cast<std::uint16_t>(camera->config().height_px)};
  } else {
    sensor = extent_of(given);
  }

  std::unique_ptr<mot::MultiTracker> tracker = make_tracker(args, sensor);

  StagingFolder staging(args.out, args.force);
  const fs::path dir = staging.path();
  TrackWriter tracks(dir / "tracks.csv", placement.has_value());
  std::unique_ptr<io::TextFileWriter> detections_csv;
  if (detection) {
    detections_csv = std::make_unique<io::TextFileWriter>(dir / "detections.csv");
    detections_csv->write("t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,votes\n");
  }
  std::vector<double> tracking_ms;
  std::uint64_t windows = 0;
  double writing_s = 0.0;
  std::vector<ScoredBox> boxes;
  const auto track_window = [&](std::int64_t t_us, std::span<const ScoredBox> window) {
    const auto start = std::chrono::steady_clock::now();
    const std::span<const mot::Track> reported = tracker->update(t_us, window);
    tracking_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
    ++windows;
    const auto write_start = std::chrono::steady_clock::now();
    const auto add = [&](std::int64_t row_t_us, mot::Track t) {
      if (sensor.width > 0) t.box = clipped(t.box, sensor);
      std::optional<Eigen::Vector3d> at;
      if (placement) at = mot::box_to_world(*camera, *placement, t.box);
      tracks.add(row_t_us, t, at);
    };
    for (const mot::Track& t : reported) add(t_us, t);
    for (const mot::PastTrack& past : tracker->confirmed_history()) add(past.t_us, past.track);
    tracks.write_before(t_us - mot::kOfflineHistory_us);
    writing_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
  };

  nlohmann::ordered_json summary;
  if (detection) {
    const DetectorRunStats stats = detection->run(
        [&](std::int64_t t_end_us, std::span<const detect::Detection> found) {
          const auto write_start = std::chrono::steady_clock::now();
          boxes.clear();
          for (const detect::Detection& d : found) {
            write_detection(*detections_csv, t_end_us, d);
            boxes.push_back({t_end_us, {d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px}, d.score});
          }
          writing_s +=
              std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
          track_window(t_end_us, boxes);
        },
        writing_s);
    detections_csv->close();
    summary = detector_summary(stats, args.detector.window_ms);
  } else {
    // Windows without boxes are not in a detections file: they are stepped through, so that a
    // track coasts as it would live.
    std::size_t i = 0;
    std::int64_t t_us = given.empty() ? 0 : given.front().t_us;
    while (i < given.size()) {
      boxes.clear();
      while (i < given.size() && given[i].t_us <= t_us) boxes.push_back(given[i++]);
      track_window(t_us, boxes);
      if (i < given.size() && given[i].t_us - t_us > 50 * window_us) {
        t_us = given[i].t_us;  // a long gap: jump, the tracks will have been dropped
      } else {
        t_us += window_us;
        if (i < given.size() && given[i].t_us < t_us) t_us = given[i].t_us;
      }
    }
    summary["detections_file"] = args.detections;
    summary["window_ms"] = args.detector.window_ms;
    summary["detections"] = given.size();
  }
  tracks.close();
  summary["tracker"] = std::string(tracker->name());
  summary["tracked_windows"] = windows;
  summary["track_rows"] = tracks.rows();
  summary["identities"] = tracker->identities();
  summary["tracking_ms"] = {{"p50", percentile(tracking_ms, 0.5)},
                            {"p99", percentile(tracking_ms, 0.99)}};
  if (placement) {
    summary["world"] = {
        {"camera_pose_from", placement_source},
        {"plane_z_m",
         placement->plane_z_m ? nlohmann::json(*placement->plane_z_m) : nlohmann::json(nullptr)},
        {"drone_width_m", placement->drone_width_m ? nlohmann::json(*placement->drone_width_m)
                                                   : nlohmann::json(nullptr)}};
  }
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");
  staging.commit();
  std::cout << "tracked " << tracker->identities() << " drones (" << tracker->name() << ") in "
            << with_separators(windows) << " windows, " << with_separators(tracks.rows())
            << " track rows -> " << args.out << "\n";
}

}  // namespace

void register_mot(CLI::App& app) {
  auto args = std::make_shared<MotArguments>();
  CLI::App* command = app.add_subcommand(
      "mot", "Detect drones without markers and keep their identities (or track given boxes)");
  add_detector_options(*command, args->detector, false);
  command->add_option("--detections", args->detections,
                      "Track these boxes (a detections.csv) instead of detecting");
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_option("--tracker", args->tracker,
                      "kalman (the default: Kalman filters, optimal assignment) or idtrack (the "
                      "paper's nearest-neighbour rule)");
  command->add_option("--chassis-width-px", args->chassis_width_px,
                      "IDTrack's chassis width (default 0: each drone's last box width)");
  command->add_option("--scenario", args->scenario,
                      "The camera's pose, from a scenario (default: the scenario.yaml beside the "
                      "events, as the simulator writes)");
  command->add_option("--plane-z-m", args->plane_z_m,
                      "The drones fly at this height: rows carry x_m,y_m,z_m");
  command->add_option(
      "--drone-width-m", args->drone_width_m,
      "Or their width: the range comes from the box size (default with a scenario: its "
      "drones' width)");
  command->add_flag("--live", args->live,
                    "Rows as a live tracker gives them: a kalman track's start at its "
                    "confirmation (default: at its first detection, written once confirmed)");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_mot(*args); });
}

}  // namespace evmocap::cli
