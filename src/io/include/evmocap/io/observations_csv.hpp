#pragma once

/// @file
/// @brief 2D marker observations as CSV with a header: `t_s,body,marker,u_px,v_px` first, in
/// that order; more columns may follow (and are ignored on reading).

#include <evmocap/core/marker_model.hpp>
#include <filesystem>
#include <string>
#include <vector>

namespace evmocap::io {

/// @brief Reads observations; `body` names are looked up in `model`.
/// @throws IoError when unreadable; FormatError naming the line and byte for a bad header, a
/// malformed line, an unknown body or marker, or a time earlier than the line before.
[[nodiscard]] std::vector<MarkerObservation> read_observations_csv(
    const std::filesystem::path& path, const MarkerModel& model);
[[nodiscard]] std::vector<MarkerObservation> parse_observations_csv(const std::string& text,
                                                                    const std::string& file,
                                                                    const MarkerModel& model);

}  // namespace evmocap::io
