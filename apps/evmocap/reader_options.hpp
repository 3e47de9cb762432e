#pragma once

// Command-line options shared by every command that reads events.

#include <CLI/CLI.hpp>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/io/event_reader.hpp>
#include <string>

namespace evmocap::cli {

struct ReaderArguments {
  std::string format;    ///< forced input format name, empty to detect
  std::string topic;     ///< ROS topic
  std::string geometry;  ///< "WxH" override
  std::int64_t max_backward_step_us{10000};
  std::int64_t reorder_us{0};
  const CLI::Option* reorder_option{nullptr};  ///< to tell a given --reorder-us 0 from none

  /// @throws ConfigError on an unknown format name or a malformed geometry.
  [[nodiscard]] io::ReaderOptions options() const;
  [[nodiscard]] bool reorder_given() const {
    return reorder_option != nullptr && reorder_option->count() > 0;
  }
};

/// @brief A reader of `path` that hands its events out in time order. Unless --reorder-us was
/// given, the first million events are read once to see whether the file was written out of
/// order (at least 10 events, and one in a thousand, behind the newest before them); if so it
/// is opened again to put them back in order within twice the largest step back seen (at least
/// 1 ms, at most --max-backward-step-us). A file that is in order is read once more from its
/// start; a pipe is read once, as given. @param reorder_us set to the horizon used (0: none).
std::unique_ptr<io::EventReader> open_in_time_order(const std::string& path,
                                                    const ReaderArguments& arguments,
                                                    std::int64_t& reorder_us);

void add_reader_options(CLI::App& command, ReaderArguments& arguments);

/// @brief open_in_time_order(), with a note on stderr when the file is put back in order.
std::unique_ptr<io::EventReader> open_events(const std::string& path,
                                             const ReaderArguments& arguments,
                                             std::int64_t& reorder_us);

/// @return the camera's sensor size. @throws ConfigError naming `camera_file` when the events
/// state another one.
SensorGeometry camera_sensor(const CameraModel& camera, const io::EventReader& reader,
                             const std::string& camera_file);

/// @return a geometry from "WxH", e.g. "640x480". @throws ConfigError.
SensorGeometry parse_geometry(const std::string& text, const std::string& option);

}  // namespace evmocap::cli
