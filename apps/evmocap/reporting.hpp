#pragma once

// What the CLI tells the user about a file beyond its events: skips and repairs as one warning
// line on stderr, and thousands separators for counts.

#include <cstdint>
#include <evmocap/core/marker_model.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/pose/intrinsics.hpp>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

namespace evmocap::cli {

/// @return n with thousands separators: 1,234,567.
std::string with_separators(std::uint64_t n);

/// @return the value at `fraction` (0.5: the median) of `values`, 0 for none.
double percentile(std::vector<double> values, double fraction);

/// @return `name` with every character but letters, digits, - and _ replaced by _ (for file
/// names made from body names).
std::string file_safe(const std::string& name);

/// @return one TUM writer per body of `model`, `DIR/<body>.tum`, for camera_from_body poses.
std::vector<std::unique_ptr<io::TumWriter>> open_body_trajectories(const std::filesystem::path& dir,
                                                                   const MarkerModel& model);
/// @return the skips and repairs of a finished read, in words; empty when there were none.
std::string describe_skips(const io::ReadCounters& counters, const io::FileInfo& info);
/// More clamped backward steps than this: the file is out of order, not a sensor's hiccups.
inline constexpr std::uint64_t kOutOfOrderClampedEvents = 1000;
/// @brief Prints describe_skips() as "evmocap: warning: FILE: ..." on stderr, if not empty.
void warn_skips(const std::string& file, const io::ReadCounters& counters,
                const io::FileInfo& info);

/// @brief Warns on stderr of each body of exactly three LEDs: two mirror poses fit three points
/// exactly, and nothing in the image tells them apart, so its pose may be tracked on the wrong
/// one (fewer than three is an error of the pose stage).
void warn_ambiguous_bodies(const std::string& file, const MarkerModel& model);

/// @brief Checks that a camera file fits the observations (pose::check_camera_fit); warns on
/// stderr when it does not. @return the check, for summary.json (camera_fit_json).
pose::CameraFit check_camera_file(const std::string& file, const CameraModel& camera,
                                  const MarkerModel& model,
                                  std::span<const MarkerObservation> observations);
nlohmann::ordered_json camera_fit_json(const pose::CameraFit& fit);

}  // namespace evmocap::cli
