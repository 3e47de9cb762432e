#pragma once

// DIR/pose_quality.csv beside the TUM trajectories: for every pose written, how many LEDs it
// used, how well it reprojects them, its uncertainty and whether a mirror pose still competes.

#include <evmocap/core/marker_model.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/pose/pnp.hpp>
#include <filesystem>

namespace evmocap::cli {

class PoseQualityCsv {
 public:
  PoseQualityCsv(const std::filesystem::path& path, const MarkerModel& model);
  /// @brief One row for a pose written at t_s.
  void write(double t_s, const pose::PoseEstimate& estimate);
  void close() { out_.close(); }

 private:
  const MarkerModel& model_;
  io::TextFileWriter out_;
};

}  // namespace evmocap::cli
