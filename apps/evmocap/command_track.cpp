// evmocap track EVENTS --camera CAM.yaml --markers MARKERS.yaml --out DIR: LED markers to poses.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/core/event_slicing.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/marker_yaml.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/markers/marker_tracker.hpp>
#include <evmocap/pose/body_tracker.hpp>
#include <evmocap/pose/pnp.hpp>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv_line.hpp"
#include "event_feed.hpp"
#include "output_folder.hpp"
#include "pose_quality.hpp"
#include "progress.hpp"
#include "reader_options.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

struct TrackArguments {
  std::string events;
  std::string camera;
  std::string markers;
  std::string out;
  double window_us{1000.0};
  double sigma_hz{30.0};
  double min_period_sigma_us{20.0};
  double max_period_sigma_us{80.0};
  double gap_s{0.01};
  double reject_px{5.0};
  bool force{false};
  ReaderArguments reader;
};

void run_track(const TrackArguments& args) {
  if (!(args.reject_px > 0.0)) throw ConfigError("--reject-px", "must be > 0");
  const CameraModel camera = io::read_camera_yaml(args.camera);
  const MarkerModel model = io::read_marker_yaml(args.markers);
  warn_ambiguous_bodies(args.markers, model);
  std::int64_t reorder_us = 0;
  const auto reader = open_events(args.events, args.reader, reorder_us);
  auto batch = reader->next();
  const SensorGeometry sensor = camera_sensor(camera, *reader, args.camera);
  markers::MarkerTracker::Config config;
  config.maps.window_us = args.window_us;
  config.maps.sigma_hz = args.sigma_hz;
  config.maps.min_period_sigma_us = args.min_period_sigma_us;
  config.maps.max_period_sigma_us = std::max(args.max_period_sigma_us, args.min_period_sigma_us);
  config.maps.measure_interval_spread = args.max_period_sigma_us > args.min_period_sigma_us;
  markers::MarkerTracker tracker(sensor, model, config);
  pose::BodyTracker solver(camera, model);

  StagingFolder staging(args.out, args.force);
  const std::filesystem::path dir = staging.path();
  std::vector<std::unique_ptr<io::TumWriter>> trajectories = open_body_trajectories(dir, model);
  io::TextFileWriter observations_csv(dir / "observations.csv");
  observations_csv.write("t_s,body,marker,u_px,v_px,quality,distance_px\n");
  io::TextFileWriter rejected_csv(dir / "rejected_observations.csv");
  rejected_csv.write("t_s,body,marker,u_px,v_px,quality,distance_px\n");
  std::uint64_t kept_count = 0;
  std::uint64_t rejected_count = 0;
  PoseQualityCsv quality_csv(dir / "pose_quality.csv", model);

  std::vector<std::size_t> pose_counts(model.bodies.size(), 0);
  std::vector<double> last_pose_s(model.bodies.size(), -1.0);
  std::vector<double> first_pose_s(model.bodies.size(), -1.0);
  std::vector<std::vector<std::pair<double, double>>> gaps(model.bodies.size());
  std::vector<double> latencies_us;
  std::uint64_t events = 0;
  double processing_s = 0.0;
  std::chrono::steady_clock::time_point delivery_start;
  double writing_s = 0.0;  // output formatting inside the callback: not processing
  std::vector<std::optional<RigidTransform>> window_poses(model.bodies.size());
  std::vector<MarkerObservation> camera_sample;
  constexpr std::size_t kCameraSampleMax = 100000;
  std::uint64_t windows_seen = 0;
  const auto on_observations = [&](std::span<const MarkerObservation> observations) {
    // LEDs held from an earlier window (older than its newest) were written then.
    std::int64_t newest_us = std::numeric_limits<std::int64_t>::min();
    for (const MarkerObservation& o : observations) newest_us = std::max(newest_us, o.t_us);
    for (std::size_t b = 0; b < model.bodies.size(); ++b) {
      const auto estimate = solver.update(b, observations);
      window_poses[b].reset();
      if (!estimate) {
        // Its LEDs are judged by where the filter still holds it: most such windows are of
        // LEDs the gate refused.
        window_poses[b] = solver.gated_pose(b, newest_us);
        continue;
      }
      window_poses[b] = estimate->camera_from_body;
      latencies_us.push_back(std::chrono::duration<double, std::micro>(
                                 std::chrono::steady_clock::now() - delivery_start)
                                 .count());
      const double t_s = static_cast<double>(estimate->t_us) * 1e-6;
      const auto pose_write_start = std::chrono::steady_clock::now();
      trajectories[b]->write(estimate->t_us, estimate->camera_from_body);
      quality_csv.write(t_s, *estimate);
      writing_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - pose_write_start)
              .count();
      if (last_pose_s[b] >= 0.0 && t_s - last_pose_s[b] > args.gap_s)
        gaps[b].emplace_back(last_pose_s[b], t_s);
      if (first_pose_s[b] < 0.0) first_pose_s[b] = t_s;
      last_pose_s[b] = t_s;
      ++pose_counts[b];
    }
    const auto write_start = std::chrono::steady_clock::now();
    // An LED that the body's pose puts far from where it is seen is another LED read for it.
    // Every 20th window's well-read LEDs are kept to check the camera file by, at the end.
    const bool sample = ++windows_seen % 20 == 0 && camera_sample.size() < kCameraSampleMax;
    for (const MarkerObservation& o : observations) {
      if (o.t_us != newest_us) continue;
      const std::optional<RigidTransform>& pose = window_poses[o.body];
      const double distance_px =
          pose ? pose::reprojection_distance_px(camera, model.bodies[o.body], *pose, o) : 0.0;
      const bool rejected = pose && !(distance_px <= args.reject_px);
      CsvLine line(rejected ? rejected_csv : observations_csv);
      line.fixed(static_cast<double>(o.t_us) * 1e-6, 6)
          .text(model.bodies[o.body].name)
          .integer(o.marker)
          .fixed(o.u_px, 4)
          .fixed(o.v_px, 4)
          .fixed(o.quality, 3);
      if (pose)
        line.fixed(std::min(distance_px, 1e6), 3);
      else
        line.text("");
      line.end();
      ++(rejected ? rejected_count : kept_count);
      if (sample && pose && !rejected) camera_sample.push_back(o);
    }
    writing_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
  };
  ProgressBar progress("tracking");
  const FeedResult fed =
      feed_events(*reader, std::move(batch), sensor, args.events, args.camera, progress,
                  [&](EventSpan delivery, std::chrono::steady_clock::time_point start) {
                    delivery_start = start;
                    tracker.add(delivery, on_observations);
                  });
  events = fed.events;
  processing_s = fed.processing_s;
  progress.finish();
  warn_skips(args.events, reader->counters(), reader->info());
  processing_s = std::max(processing_s - writing_s, 1e-9);
  for (auto& writer : trajectories) writer->close();
  observations_csv.close();
  rejected_csv.close();
  quality_csv.close();

  nlohmann::ordered_json summary;
  summary["events"] = events;
  summary["events_per_s"] = processing_s > 0.0 ? static_cast<double>(events) / processing_s : 0.0;
  summary["latency_us"] = {{"p50", percentile(latencies_us, 0.5)},
                           {"p99", percentile(latencies_us, 0.99)}};
  nlohmann::ordered_json poses = nlohmann::ordered_json::object();
  nlohmann::ordered_json gap_json = nlohmann::ordered_json::object();
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    poses[model.bodies[b].name] = pose_counts[b];
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const auto& [start, end] : gaps[b]) list.push_back({start, end});
    gap_json[model.bodies[b].name] = list;
  }
  summary["observations"] = kept_count;
  summary["rejected_observations"] = rejected_count;
  summary["poses"] = poses;
  summary["gaps"] = gap_json;
  summary["window_us"] = args.window_us;
  summary["timestamp_resolution_us"] = tracker.timestamp_resolution_us();
  summary["interval_spread_us"] = tracker.interval_spread_us();
  summary["period_floor_us"] = tracker.period_floor_us();
  summary["reorder_us"] = reorder_us;
  summary["camera_fit"] =
      camera_fit_json(check_camera_file(args.camera, camera, model, camera_sample));
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");
  staging.commit();

  if (tracker.timestamp_resolution_us() > 1.0)
    std::cerr << "evmocap: note: " << args.events << ": event times tick in "
              << tracker.timestamp_resolution_us()
              << " us; the frequency tolerances allow for it\n";
  if (tracker.period_floor_us() > args.min_period_sigma_us)
    std::cerr << "evmocap: note: " << args.events << ": the events' latency spreads an LED's "
              << "intervals by " << std::lround(tracker.interval_spread_us())
              << " us; the period tolerances are at least "
              << std::lround(tracker.period_floor_us()) << " us\n";

  std::cout << "tracked " << with_separators(events) << " events ("
            << static_cast<double>(events) / std::max(processing_s, 1e-9) / 1e6 << " M events/s): ";
  for (std::size_t b = 0; b < model.bodies.size(); ++b)
    std::cout << (b ? ", " : "") << model.bodies[b].name << " " << with_separators(pose_counts[b])
              << " poses";
  std::cout << " -> " << args.out << "\n";
}

}  // namespace

void register_track(CLI::App& app) {
  auto args = std::make_shared<TrackArguments>();
  CLI::App* command = app.add_subcommand(
      "track", "Track LED-marked bodies: events to marker observations and poses");
  command->add_option("events", args->events, "Event file")->required();
  command
      ->add_option("--camera", args->camera, "Camera calibration (ROS camera_info or OpenCV YAML)")
      ->required();
  command->add_option("--markers", args->markers, "Marker model (YAML)")->required();
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_option("--window-us", args->window_us, "Weight map window (default 1000 us)");
  command->add_option("--sigma-hz", args->sigma_hz, "Frequency tolerance (default 30 Hz)");
  command->add_option("--min-period-sigma-us", args->min_period_sigma_us,
                      "Least period tolerance, for event latency (default 20 us; 0: "
                      "--sigma-hz alone)");
  command->add_option("--max-period-sigma-us", args->max_period_sigma_us,
                      "Most the period tolerance widens to, for the latency spread measured at "
                      "the LEDs (default 80 us; at or below --min-period-sigma-us: not measured)");
  command->add_option("--gap-s", args->gap_s, "A pause longer than this is a gap (default 0.01 s)");
  command->add_option("--reject-px", args->reject_px,
                      "An observation this far from where its body's pose puts the LED goes to "
                      "rejected_observations.csv (default 5 px)");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  add_reader_options(*command, args->reader);
  command->callback([args] { run_track(*args); });
}

}  // namespace evmocap::cli
