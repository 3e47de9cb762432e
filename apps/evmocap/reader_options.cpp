#include "reader_options.hpp"

#include <charconv>
#include <evmocap/core/error.hpp>

namespace evmocap::cli {

SensorGeometry parse_geometry(const std::string& text, const std::string& option) {
  const std::size_t x = text.find_first_of("xX");
  unsigned width = 0, height = 0;
  const char* end = text.data() + text.size();
  if (x == std::string::npos ||
      std::from_chars(text.data(), text.data() + x, width).ptr != text.data() + x ||
      std::from_chars(text.data() + x + 1, end, height).ptr != end || width == 0 || height == 0 ||
      width > 65535 || height > 65535) {
    throw ConfigError(option, "expected WIDTHxHEIGHT, e.g. 640x480, got '" + text + "'");
  }
  return SensorGeometry{static_cast<std::uint16_t>(width), static_cast<std::uint16_t>(height)};
}

io::ReaderOptions ReaderArguments::options() const {
  io::ReaderOptions options;
  if (!format.empty()) {
    options.format = io::format_from_name(format);
    if (!options.format) throw ConfigError("--format", "unknown format '" + format + "'");
  }
  options.topic = topic;
  if (!geometry.empty()) options.geometry = parse_geometry(geometry, "--geometry");
  options.max_backward_step_us = max_backward_step_us;
  options.reorder_us = reorder_us;
  return options;
}

void add_reader_options(CLI::App& command, ReaderArguments& arguments) {
  command.add_option("--format", arguments.format,
                     "Input format instead of detecting it: text, aedat2, aedat3, aedat4, evt2, "
                     "evt21, evt3, dat, rosbag1, rosbag2, mcap");
  command.add_option("--topic", arguments.topic,
                     "ROS bags: the event topic to read (default: the first)");
  command.add_option("--geometry", arguments.geometry,
                     "Sensor size WIDTHxHEIGHT, overriding what the file states");
  command
      .add_option("--max-backward-step-us", arguments.max_backward_step_us,
                  "Backward time steps up to this are clamped, larger ones are errors")
      ->check(CLI::NonNegativeNumber);
  command
      .add_option("--reorder-us", arguments.reorder_us,
                  "Events up to this many us out of order are put back in order (a file "
                  "written frame by frame; not Prophesee RAW); default 0, clamped")
      ->check(CLI::NonNegativeNumber);
}

}  // namespace evmocap::cli
