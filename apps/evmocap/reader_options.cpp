#include "reader_options.hpp"

#include <algorithm>
#include <charconv>
#include <evmocap/core/error.hpp>
#include <filesystem>
#include <iostream>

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

std::unique_ptr<io::EventReader> open_in_time_order(const std::string& path,
                                                    const ReaderArguments& arguments,
                                                    std::int64_t& reorder_us) {
  io::ReaderOptions options = arguments.options();
  reorder_us = options.reorder_us;
  // A pipe cannot be read twice: only a regular file is looked at first.
  std::error_code error;
  if (arguments.reorder_given() || !std::filesystem::is_regular_file(path, error))
    return io::open_event_reader(path, options);
  auto reader = io::open_event_reader(path, options);
  if (!io::can_reorder(reader->info().format)) return reader;
  constexpr std::uint64_t kScannedEvents = 1'000'000;
  std::uint64_t scanned = 0;
  while (scanned < kScannedEvents) {
    const auto batch = reader->next();
    if (!batch) break;
    scanned += batch->events.size();
  }
  const io::ReadCounters& seen = reader->counters();
  if (seen.time_clamped >= 10 && seen.time_clamped * 1000 >= scanned) {
    constexpr std::int64_t kLeastHorizonUs = 1000;
    const auto largest_us = static_cast<std::int64_t>(
        std::min<std::uint64_t>(seen.largest_backward_step_us, 1ull << 40));
    options.reorder_us =
        std::clamp(2 * largest_us, std::min(kLeastHorizonUs, options.max_backward_step_us),
                   std::max<std::int64_t>(options.max_backward_step_us, 1));
    try {
      reader = io::open_event_reader(path, options);
      reorder_us = options.reorder_us;
      return reader;
    } catch (const ConfigError&) {  // a container whose payload keeps its own order
      options.reorder_us = 0;
    }
  }
  return io::open_event_reader(path, options);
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
  arguments.reorder_option =
      command
          .add_option("--reorder-us", arguments.reorder_us,
                      "Events up to this many us out of order are put back in order (a file "
                      "written frame by frame; not Prophesee RAW); default 0, clamped (track: "
                      "found from the file's first events; 0 turns that off)")
          ->check(CLI::NonNegativeNumber);
}

std::unique_ptr<io::EventReader> open_events(const std::string& path,
                                             const ReaderArguments& arguments,
                                             std::int64_t& reorder_us) {
  auto reader = open_in_time_order(path, arguments, reorder_us);
  if (reorder_us > 0 && !arguments.reorder_given())
    std::cerr << "evmocap: note: " << path
              << ": the events are not in time order; they are put back in order within "
              << reorder_us << " us (--reorder-us)\n";
  return reader;
}

SensorGeometry camera_sensor(const CameraModel& camera, const io::EventReader& reader,
                             const std::string& camera_file) {
  const auto geometry = reader.info().geometry;
  const SensorGeometry sensor{static_cast<std::uint16_t>(camera.width_px()),
                              static_cast<std::uint16_t>(camera.height_px())};
  if (geometry && !(*geometry == sensor))
    throw ConfigError("--camera",
                      "the camera is " + std::to_string(sensor.width) + "x" +
                          std::to_string(sensor.height) + " but the events are from a " +
                          std::to_string(geometry->width) + "x" + std::to_string(geometry->height) +
                          " sensor",
                      camera_file);
  return sensor;
}

}  // namespace evmocap::cli
