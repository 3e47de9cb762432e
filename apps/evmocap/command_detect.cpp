// evmocap detect EVENTS --camera CAM.yaml --out DIR: marker-less drones, one box per drone per
// window.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/core/event_slicing.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/text_file.hpp>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv_line.hpp"
#include "event_feed.hpp"
#include "output_folder.hpp"
#include "progress.hpp"
#include "reader_options.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

struct DetectArguments {
  std::string events;
  std::string camera;
  std::string out;
  std::string detector;
  std::string model;
  double window_ms{20.0};
  double min_score{detect::RotorDetectorConfig{}.min_score};
  bool force{false};
  ReaderArguments reader;
};

void run_detect(const DetectArguments& args) {
  const std::string detector =
      args.detector.empty() ? (args.model.empty() ? "rotor" : "cnn") : args.detector;
  if (detector != "rotor" && detector != "cnn")
    throw ConfigError("--detector", "'" + detector + "' is neither rotor nor cnn");
  if (detector == "cnn")
    throw ConfigError("--detector",
                      "the CNN detector is not built yet; --detector rotor needs no model");
  if (!args.model.empty()) throw ConfigError("--model", "the rotor detector takes no model");
  if (!(args.window_ms > 0.0) || args.window_ms > 10000.0)
    throw ConfigError("--window-ms", "must lie in (0, 10000]");
  const auto window_us = static_cast<std::int64_t>(std::llround(args.window_ms * 1000.0));
  if (window_us < 1) throw ConfigError("--window-ms", "must be at least 1 us");
  const CameraModel camera = io::read_camera_yaml(args.camera);
  std::int64_t reorder_us = 0;
  const auto reader = open_events(args.events, args.reader, reorder_us);
  auto batch = reader->next();
  const SensorGeometry sensor = camera_sensor(camera, *reader, args.camera);
  detect::RotorDetectorConfig config;
  config.sensor = sensor;
  config.window_us = window_us;
  config.min_score = args.min_score;
  detect::RotorDetector rotor(config);

  StagingFolder staging(args.out, args.force);
  const std::filesystem::path dir = staging.path();
  io::TextFileWriter csv(dir / "detections.csv");
  csv.write("t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,votes\n");
  std::uint64_t windows = 0;
  std::uint64_t detections = 0;
  std::uint64_t events = 0;
  std::vector<double> latencies_ms;
  double processing_s = 0.0;
  double writing_s = 0.0;
  std::chrono::steady_clock::time_point delivery_start;
  const auto on_window = [&](std::int64_t t_end_us, std::span<const detect::Detection> boxes,
                             std::size_t) {
    latencies_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - delivery_start)
            .count());
    const auto write_start = std::chrono::steady_clock::now();
    ++windows;
    for (const detect::Detection& d : boxes) {
      CsvLine(csv)
          .fixed(static_cast<double>(t_end_us) * 1e-6, 6)
          .fixed(d.x_min_px, 2)
          .fixed(d.y_min_px, 2)
          .fixed(d.x_max_px, 2)
          .fixed(d.y_max_px, 2)
          .fixed(d.score, 4)
          .integer(d.votes)
          .end();
      ++detections;
    }
    writing_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
  };
  ProgressBar progress("detecting");
  const FeedResult fed =
      feed_events(*reader, std::move(batch), sensor, args.events, args.camera, progress,
                  [&](EventSpan delivery, std::chrono::steady_clock::time_point start) {
                    delivery_start = start;
                    rotor.push(delivery, on_window);
                  });
  events = fed.events;
  processing_s = fed.processing_s;
  delivery_start = std::chrono::steady_clock::now();
  rotor.flush(on_window);
  processing_s +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - delivery_start).count();
  progress.finish();
  warn_skips(args.events, reader->counters(), reader->info());
  processing_s = std::max(processing_s - writing_s, 1e-9);
  csv.close();

  nlohmann::ordered_json summary;
  summary["detector"] = detector;
  summary["window_ms"] = args.window_ms;
  summary["windows"] = windows;
  summary["detections"] = detections;
  summary["events"] = events;
  summary["events_per_s"] = static_cast<double>(events) / processing_s;
  summary["frames_per_s"] = static_cast<double>(windows) / processing_s;
  summary["latency_ms"] = {{"p50", percentile(latencies_ms, 0.5)},
                           {"p99", percentile(latencies_ms, 0.99)}};
  summary["reorder_us"] = reorder_us;
  io::write_text_file(dir / "summary.json", summary.dump(2) + "\n");
  staging.commit();
  std::cout << "detected " << with_separators(detections) << " boxes in "
            << with_separators(windows) << " windows of " << with_separators(events) << " events ("
            << static_cast<double>(events) / processing_s / 1e6 << " M events/s) -> " << args.out
            << "\n";
}

}  // namespace

void register_detect(CLI::App& app) {
  auto args = std::make_shared<DetectArguments>();
  CLI::App* command =
      app.add_subcommand("detect", "Detect drones without markers: one box per drone per window");
  command->add_option("events", args->events, "Event file")->required();
  command
      ->add_option("--camera", args->camera,
                   "Camera calibration (its size is the sensor's, for files that do not state it)")
      ->required();
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_option("--detector", args->detector,
                      "rotor (blade-pass frequency, no training; the default without --model) or "
                      "cnn (not built yet)");
  command->add_option("--model", args->model, "A trained CNN detector (for --detector cnn)");
  command->add_option("--window-ms", args->window_ms, "Window length (default 20 ms)");
  command->add_option("--min-score", args->min_score,
                      "Boxes scoring lower are not written (default 0.1)");
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  add_reader_options(*command, args->reader);
  command->callback([args] { run_detect(*args); });
}

}  // namespace evmocap::cli
