// evmocap convert IN OUT [--to FORMAT]: rewrite an event file in another format.

#include <evmocap/core/error.hpp>
#include <evmocap/core/event_statistics.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/event_writer.hpp>
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "progress.hpp"
#include "reader_options.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

struct ConvertArguments {
  std::string input;
  std::string output;
  std::string to;
  bool text_microseconds{false};
  bool text_geometry_line{false};
  bool lz4_high{false};
  ReaderArguments reader;
};

io::FileFormat output_format(const ConvertArguments& args) {
  if (!args.to.empty()) {
    const auto format = io::format_from_name(args.to);
    if (!format || !io::can_write(*format)) {
      throw ConfigError("--to", "cannot write '" + args.to +
                                    "' (writable: text, evt2, evt3, dat, aedat2, aedat4)");
    }
    return *format;
  }
  const auto format = io::format_from_extension(args.output);
  if (!format || !io::can_write(*format)) {
    throw ConfigError("--to", "cannot tell the output format from '" + args.output +
                                  "'; name it with --to (text, evt2, evt3, dat, aedat2, aedat4)");
  }
  return *format;
}

/// The sensor size the events need, for inputs that do not state one: one pass over the file.
SensorGeometry geometry_from_events(const ConvertArguments& args) {
  const auto reader = io::open_event_reader(args.input, args.reader.options());
  EventStatistics stats;
  ProgressBar progress("scanning");
  while (const auto batch = reader->next()) {
    stats.add(batch->events);
    progress.update(reader->bytes_consumed(), reader->bytes_total());
  }
  if (stats.count() == 0) return SensorGeometry{1, 1};
  return SensorGeometry{static_cast<std::uint16_t>(std::min<int>(stats.x_max() + 1, 65535)),
                        static_cast<std::uint16_t>(std::min<int>(stats.y_max() + 1, 65535))};
}

void run_convert(const ConvertArguments& args) {
  const io::FileFormat format = output_format(args);
  const std::unique_ptr<io::EventReader> reader =
      io::open_event_reader(args.input, args.reader.options());
  std::optional<io::EventBatchView> batch = reader->next();  // bags state their size in messages
  io::WriterOptions options;
  options.geometry = reader->info().geometry;
  options.recording_date = reader->info().recording_date;
  if (!reader->info().camera.empty()) options.camera = reader->info().camera;
  options.text_microseconds = args.text_microseconds;
  options.text_geometry_line = args.text_geometry_line;
  options.aedat4_lz4_high = args.lz4_high;
  if (!options.geometry && format != io::FileFormat::kText) {
    options.geometry = geometry_from_events(args);
    std::cerr << "evmocap: note: " << args.input << " states no sensor size; using "
              << options.geometry->width << "x" << options.geometry->height
              << " from its events (set it with --geometry)\n";
  }
  const std::unique_ptr<io::EventWriter> writer =
      io::open_event_writer(args.output, format, options);
  ProgressBar progress("converting");
  for (; batch; batch = reader->next()) {
    writer->write_triggers(batch->triggers);
    writer->write(batch->events);
    progress.update(reader->bytes_consumed(), reader->bytes_total());
  }
  writer->close();
  progress.finish();
  warn_skips(args.input, reader->counters(), reader->info());
  if (writer->triggers_dropped() > 0) {
    std::cerr << "evmocap: warning: " << with_separators(writer->triggers_dropped())
              << " triggers not written (" << io::describe(format) << " has no triggers)\n";
  }
  std::cout << "wrote " << with_separators(writer->events_written()) << " events and "
            << with_separators(writer->triggers_written()) << " triggers to " << args.output << " ["
            << io::to_string(format) << ", " << with_separators(writer->bytes_written())
            << " bytes]\n";
}

}  // namespace

void register_convert(CLI::App& app) {
  auto args = std::make_shared<ConvertArguments>();
  CLI::App* command = app.add_subcommand("convert", "Rewrite an event file in another format");
  command->add_option("input", args->input, "Event file (any supported format)")->required();
  command->add_option("output", args->output, "File to write (replaced only when complete)")
      ->required();
  command->add_option("--to", args->to,
                      "Output format: text, evt2, evt3, dat, aedat2, aedat4 (default: from the "
                      "output's extension: .txt .raw .dat .aedat .aedat4)");
  command->add_flag("--text-us", args->text_microseconds,
                    "Text output: integer microseconds instead of seconds");
  command->add_flag("--text-geometry-line", args->text_geometry_line,
                    "Text output: first line 'width height' (rpg_e2vid convention)");
  command->add_flag("--lz4-high", args->lz4_high, "AEDAT 4 output: LZ4 high compression");
  add_reader_options(*command, args->reader);
  command->callback([args] { run_convert(*args); });
}

}  // namespace evmocap::cli
