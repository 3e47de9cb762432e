#pragma once

// The demo's marker-less part: the paper's six-drone arena simulated, every drone found by the
// rotor detector and kept by both trackers, scored against the simulator's boxes.

#include <filesystem>
#include <string>

namespace evmocap::cli {

struct MarkerlessDemoResult {
  std::string table;  ///< the figures beside the paper's
  double precision{0.0};
  double recall{0.0};
  double kalman_idf1{0.0};
};

/// Simulates `scenario` for `duration_s`, detects and tracks, writes `dir`/detections.csv,
/// tracks.csv, idtrack_tracks.csv, summary.json and frame.png.
/// @throws ConfigError, IoError.
MarkerlessDemoResult run_markerless_demo(const std::filesystem::path& scenario, double duration_s,
                                         const std::filesystem::path& dir);

}  // namespace evmocap::cli
