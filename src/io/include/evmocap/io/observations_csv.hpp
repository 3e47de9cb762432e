#pragma once

/// @file
/// @brief 2D marker observations as CSV with a header: `t_s,body,marker,u_px,v_px` first, in
/// that order; more columns may follow (and are ignored on reading, but for a `visible` column,
/// as the simulator's `gt/leds.csv` has: a line whose `visible` is 0 is an LED not seen).

#include <evmocap/core/marker_model.hpp>
#include <filesystem>
#include <string>
#include <vector>

namespace evmocap::io {

/// @brief What reading an observations file set right or left out.
struct ObservationsCsvCounts {
  std::size_t out_of_order{0};  ///< lines earlier than a line before them (sorted into place)
  std::size_t unseen{0};  ///< lines whose u_px or v_px is NaN or empty, or visible 0: not seen
};

/// @brief Reads observations in time order; `body` names are looked up in `model`. Lines in
/// another order (a file written LED by LED, track by track) are sorted by time, stably, and
/// lines of an LED not seen (u_px or v_px NaN or empty) are left out.
/// @throws IoError when unreadable; FormatError naming the line and byte for a bad header, a
/// malformed line, or an unknown body or marker.
[[nodiscard]] std::vector<MarkerObservation> read_observations_csv(
    const std::filesystem::path& path, const MarkerModel& model,
    ObservationsCsvCounts* counts = nullptr);
[[nodiscard]] std::vector<MarkerObservation> parse_observations_csv(
    const std::string& text, const std::string& file, const MarkerModel& model,
    ObservationsCsvCounts* counts = nullptr);

}  // namespace evmocap::io
