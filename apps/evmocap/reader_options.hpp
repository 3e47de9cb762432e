#pragma once

// Command-line options shared by every command that reads events.

#include <CLI/CLI.hpp>
#include <evmocap/io/event_reader.hpp>
#include <string>

namespace evmocap::cli {

struct ReaderArguments {
  std::string format;    ///< forced input format name, empty to detect
  std::string topic;     ///< ROS topic
  std::string geometry;  ///< "WxH" override
  std::int64_t max_backward_step_us{10000};
  std::int64_t reorder_us{0};

  /// @throws ConfigError on an unknown format name or a malformed geometry.
  [[nodiscard]] io::ReaderOptions options() const;
};

void add_reader_options(CLI::App& command, ReaderArguments& arguments);

/// @return a geometry from "WxH", e.g. "640x480". @throws ConfigError.
SensorGeometry parse_geometry(const std::string& text, const std::string& option);

}  // namespace evmocap::cli
