#pragma once

/// @file
/// @brief Boxes as CSV with a header.
/// - Detections: `t_s,x_min_px,y_min_px,x_max_px,y_max_px,score`, more columns may follow (what
///   `evmocap detect` writes).
/// - Ground truth: `t_s,body,x_min_px,y_min_px,x_max_px,y_max_px`, then optionally
///   `visible_fraction` (the simulator's `gt/boxes.csv`); more columns may follow.

#include <evmocap/core/image_box.hpp>
#include <filesystem>
#include <string>
#include <vector>

namespace evmocap::io {

/// @throws IoError when unreadable; FormatError naming the line and byte for a bad header, a
/// malformed line or a box whose max edge lies before its min edge.
[[nodiscard]] std::vector<ScoredBox> read_detections_csv(const std::filesystem::path& path);
[[nodiscard]] std::vector<ScoredBox> parse_detections_csv(const std::string& text,
                                                          const std::string& file);
/// Tracks: `t_s,id,x_min_px,y_min_px,x_max_px,y_max_px,score`, more columns may follow (what
/// `evmocap mot` writes).
[[nodiscard]] std::vector<ScoredBox> read_tracks_csv(const std::filesystem::path& path);
[[nodiscard]] std::vector<ScoredBox> parse_tracks_csv(const std::string& text,
                                                      const std::string& file);
[[nodiscard]] std::vector<TruthBox> read_truth_boxes_csv(const std::filesystem::path& path);
[[nodiscard]] std::vector<TruthBox> parse_truth_boxes_csv(const std::string& text,
                                                          const std::string& file);

}  // namespace evmocap::io
