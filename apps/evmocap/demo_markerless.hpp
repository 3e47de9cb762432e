#pragma once

// The demo's marker-less part: the paper's six-drone arena simulated, every drone found by the
// rotor detector (and the CNN) and kept by both trackers, scored against the simulator's boxes.

#include <filesystem>
#include <string>

namespace evmocap::cli {

struct MarkerlessDemoResult {
  std::string table;  ///< the figures beside the paper's
  double precision{0.0};
  double recall{0.0};
  double kalman_idf1{0.0};
};

/// Simulates `scenario` for `duration_s`, detects (the rotor detector, and the CNN with
/// `cnn_model` when that file exists and libtorch is built in) and tracks the rotor detector's
/// boxes; writes `dir`/detections.csv, tracks.csv, idtrack_tracks.csv, summary.json, frame.png.
/// @throws ConfigError, IoError, FormatError.
MarkerlessDemoResult run_markerless_demo(const std::filesystem::path& scenario, double duration_s,
                                         const std::filesystem::path& dir,
                                         const std::filesystem::path& cnn_model);

}  // namespace evmocap::cli
