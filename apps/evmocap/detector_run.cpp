#include "detector_run.hpp"

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_detector.hpp>
#include <evmocap/io/camera_yaml.hpp>

#include "csv_line.hpp"
#include "event_feed.hpp"
#include "progress.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

[[maybe_unused]] constexpr const char* kShippedModel =
    EVMOCAP_MODEL_DIR "/drone-detector-vga.model";

}  // namespace

std::string shipped_cnn_model() {
  return kShippedModel;
}

void add_detector_options(CLI::App& command, DetectorArguments& args, bool required) {
  command.add_option("events", args.events, "Event file")->required(required);
  command
      .add_option("--camera", args.camera,
                  "Camera calibration (its size is the sensor's, for files that do not state it)")
      ->required(required);
  command.add_option("--detector", args.detector,
                     "rotor (blade-pass frequency, no training; the default without --model) or "
                     "cnn (the default with --model)");
  command.add_option("--model", args.model,
                     "A trained CNN detector (default for --detector cnn: the shipped "
                     "models/drone-detector-vga.model)");
  command.add_option("--window-ms", args.window_ms, "Window length (default 20 ms)");
  command.add_option("--min-score", args.min_score,
                     "Boxes scoring lower are not kept (default 0.3)");
  add_reader_options(command, args.reader);
}

std::int64_t window_us_of(double window_ms) {
  if (!(window_ms > 0.0) || window_ms > 10000.0)
    throw ConfigError("--window-ms", "must lie in (0, 10000]");
  const auto window_us = static_cast<std::int64_t>(std::llround(window_ms * 1000.0));
  if (window_us < 1) throw ConfigError("--window-ms", "must be at least 1 us");
  return window_us;
}

DetectorRun::DetectorRun(const DetectorArguments& args) : args_(args) {
  stats_.detector = args.detector.empty() ? (args.model.empty() ? "rotor" : "cnn") : args.detector;
  if (stats_.detector != "rotor" && stats_.detector != "cnn")
    throw ConfigError("--detector", "'" + stats_.detector + "' is neither rotor nor cnn");
  if (stats_.detector == "rotor" && !args.model.empty())
    throw ConfigError("--model", "the rotor detector takes no model");
  if (args.min_score != -1.0 && !(args.min_score >= 0.0 && args.min_score <= 1.0))
    throw ConfigError("--min-score", "must lie in [0, 1]");
  const std::int64_t window_us = window_us_of(args.window_ms);
#ifdef EVMOCAP_WITH_TORCH
  std::shared_ptr<detect::CnnModel> model;
  if (stats_.detector == "cnn") {
    const std::string path = args.model.empty() ? kShippedModel : args.model;
    try {
      model = detect::load_cnn_model(path);
    } catch (const IoError& e) {
      throw ConfigError("--model", "cannot read '" + path + "': " + e.message());
    }
  }
#else
  if (stats_.detector == "cnn")
    throw ConfigError("--detector",
                      "this evmocap was built without libtorch (EVMOCAP_WITH_TORCH=OFF): "
                      "--detector rotor needs no model");
#endif
  const CameraModel camera = io::read_camera_yaml(args.camera);
  reader_ = open_events(args.events, args.reader, stats_.reorder_us);
  first_batch_ = reader_->next();
  sensor_ = camera_sensor(camera, *reader_, args.camera);
#ifdef EVMOCAP_WITH_TORCH
  if (model) {
    detect::CnnDetectorConfig config;
    config.sensor = sensor_;
    config.window_us = window_us;
    if (args.min_score >= 0.0) config.min_score = std::max(args.min_score, 1e-6);
    cnn_ = std::make_unique<detect::CnnDetector>(std::move(model), config);
    return;
  }
#endif
  detect::RotorDetectorConfig config;
  config.sensor = sensor_;
  config.window_us = window_us;
  if (args.min_score >= 0.0) config.min_score = args.min_score;
  rotor_ = std::make_unique<detect::RotorDetector>(config);
}

DetectorRun::~DetectorRun() = default;

DetectorRunStats DetectorRun::run(const OnWindow& on_window, double& exclude_s) {
  std::chrono::steady_clock::time_point delivery_start;
  const auto each_window = [&](std::int64_t t_end_us, std::span<const detect::Detection> boxes,
                               std::size_t) {
    stats_.latencies_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - delivery_start)
            .count());
    ++stats_.windows;
    stats_.detections += boxes.size();
    on_window(t_end_us, boxes);
  };
  ProgressBar progress("detecting");
  const FeedResult fed =
      feed_events(*reader_, std::move(first_batch_), sensor_, args_.events, args_.camera, progress,
                  [&](EventSpan delivery, std::chrono::steady_clock::time_point start) {
                    delivery_start = start;
                    if (rotor_) {
                      rotor_->push(delivery, each_window);
                    } else {
                      cnn_->push(delivery, each_window);
                    }
                  });
  stats_.events = fed.events;
  stats_.processing_s = fed.processing_s;
  delivery_start = std::chrono::steady_clock::now();
  if (rotor_) {
    rotor_->flush(each_window);
  } else {
    cnn_->flush(each_window);
  }
  stats_.processing_s +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - delivery_start).count();
  progress.finish();
  warn_skips(args_.events, reader_->counters(), reader_->info());
  stats_.processing_s = std::max(stats_.processing_s - exclude_s, 1e-9);
  return stats_;
}

void write_detection(io::TextFileWriter& csv, std::int64_t t_end_us, const detect::Detection& d) {
  CsvLine(csv)
      .fixed(static_cast<double>(t_end_us) * 1e-6, 6)
      .fixed(d.x_min_px, 2)
      .fixed(d.y_min_px, 2)
      .fixed(d.x_max_px, 2)
      .fixed(d.y_max_px, 2)
      .fixed(d.score, 4)
      .integer(d.votes)
      .end();
}

nlohmann::ordered_json detector_summary(const DetectorRunStats& stats, double window_ms) {
  nlohmann::ordered_json summary;
  summary["detector"] = stats.detector;
  summary["window_ms"] = window_ms;
  summary["windows"] = stats.windows;
  summary["detections"] = stats.detections;
  summary["events"] = stats.events;
  summary["events_per_s"] = static_cast<double>(stats.events) / stats.processing_s;
  summary["frames_per_s"] = static_cast<double>(stats.windows) / stats.processing_s;
  summary["latency_ms"] = {{"p50", percentile(stats.latencies_ms, 0.5)},
                           {"p99", percentile(stats.latencies_ms, 0.99)}};
  summary["reorder_us"] = stats.reorder_us;
  return summary;
}

void write_detector_summary(const std::filesystem::path& path, const DetectorRunStats& stats,
                            double window_ms) {
  io::write_text_file(path, detector_summary(stats, window_ms).dump(2) + "\n");
}

}  // namespace evmocap::cli
