#pragma once

// Running a marker-less detector over an event file window by window, shared by `detect` and
// `mot`: the options both take, and the speed and latency figures both report.

#include <cstdint>
#include <evmocap/detect/rotor_detector.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/text_file.hpp>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "reader_options.hpp"

namespace CLI {
class App;
}

namespace evmocap::detect {
class CnnDetector;
}

namespace evmocap::cli {

struct DetectorArguments {
  std::string events;
  std::string camera;
  std::string detector;
  std::string model;
  double window_ms{20.0};
  double min_score{-1.0};  ///< -1: the detector's own (rotor 0.1, cnn 0.3)
  ReaderArguments reader;
};

/// @return --window-ms in microseconds. @throws ConfigError outside (0, 10000] ms or under 1 us.
[[nodiscard]] std::int64_t window_us_of(double window_ms);

/// Adds EVENTS, --camera, --detector, --model, --window-ms, --min-score and the reader options.
/// `required`: EVENTS and --camera must be given.
void add_detector_options(CLI::App& command, DetectorArguments& args, bool required = true);
/// @return the trained CNN shipped in models/ (the default model of every command).
[[nodiscard]] std::string shipped_cnn_model();

struct DetectorRunStats {
  std::string detector;
  std::uint64_t windows{0};
  std::uint64_t detections{0};
  std::uint64_t events{0};
  double processing_s{0.0};          ///< detector and `on_window`, without the file's reading
  std::vector<double> latencies_ms;  ///< per window: its last event to its boxes
  std::int64_t reorder_us{0};
};

/// Checks the options and opens the file on construction (so that a bad one fails before any
/// output is made); run() then feeds it all.
class DetectorRun {
 public:
  using OnWindow = std::function<void(std::int64_t t_end_us, std::span<const detect::Detection>)>;
  /// @throws ConfigError, IoError or FormatError naming the option or file at fault.
  explicit DetectorRun(const DetectorArguments& args);
  ~DetectorRun();
  /// Calls `on_window` per window with events, in time order. `on_window`'s own time is
  /// counted in processing_s (a tracker after the detector) but not `exclude_s` it adds (files).
  DetectorRunStats run(const OnWindow& on_window, double& exclude_s);
  [[nodiscard]] SensorGeometry sensor() const { return sensor_; }

 private:
  DetectorArguments args_;
  std::unique_ptr<io::EventReader> reader_;
  std::optional<io::EventBatchView> first_batch_;
  SensorGeometry sensor_{};
  std::unique_ptr<detect::RotorDetector> rotor_;
  std::unique_ptr<detect::CnnDetector> cnn_;
  DetectorRunStats stats_;
};

/// One detections.csv row: `t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,votes`.
void write_detection(io::TextFileWriter& csv, std::int64_t t_end_us, const detect::Detection& d);
/// summary.json of a detector's run: windows, detections, events, events_per_s, frames_per_s,
/// latency_ms {p50, p99}.
nlohmann::ordered_json detector_summary(const DetectorRunStats& stats, double window_ms);
void write_detector_summary(const std::filesystem::path& path, const DetectorRunStats& stats,
                            double window_ms);

}  // namespace evmocap::cli
