#pragma once

// What `evmocap fly` (and `evmocap demo`) write from a flight: <drone>_true.tum,
// <drone>_est.tum, commands.csv, summary.json, paths and separation charts, report.html.

#include <evmocap/mission/closed_loop.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>

namespace evmocap::cli {

/// @brief Writes the flight's files into `dir`. @return the summary written.
nlohmann::ordered_json write_flight_outputs(const std::filesystem::path& dir,
                                            const mission::Mission& mission,
                                            const mission::FlightResult& result);

}  // namespace evmocap::cli
