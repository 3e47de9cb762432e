#pragma once

/// @file
/// @brief 2D marker observations as CSV with a header: `t_s,body,marker,u_px,v_px` first, in
/// that order; more columns may follow (and are ignored on reading).

#include <evmocap/core/marker_model.hpp>
#include <filesystem>
#include <string>
#include <vector>

namespace evmocap::io {

/// @brief Reads observations in time order; `body` names are looked up in `model`. Lines in
/// another order (a file written LED by LED, track by track) are sorted by time, stably.
/// @param out_of_order when given, set to the lines that were earlier than a line before them.
/// @throws IoError when unreadable; FormatError naming the line and byte for a bad header, a
/// malformed line, or an unknown body or marker.
[[nodiscard]] std::vector<MarkerObservation> read_observations_csv(
    const std::filesystem::path& path, const MarkerModel& model,
    std::size_t* out_of_order = nullptr);
[[nodiscard]] std::vector<MarkerObservation> parse_observations_csv(
    const std::string& text, const std::string& file, const MarkerModel& model,
    std::size_t* out_of_order = nullptr);

}  // namespace evmocap::io
