// evmocap info FILE... [--json]: what event files hold, one after another.

#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/core/event_statistics.hpp>
#include <evmocap/io/event_reader.hpp>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "progress.hpp"
#include "reader_options.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

struct InfoArguments {
  std::vector<std::string> files;
  bool json{false};
  ReaderArguments reader;
};

nlohmann::ordered_json info_json(const io::FileInfo& info, const EventStatistics& stats,
                                 std::uint64_t triggers) {
  nlohmann::ordered_json j;
  const bool any = stats.count() > 0;
  j["format"] = std::string(io::to_string(info.format));
  j["width"] = info.geometry ? nlohmann::ordered_json(info.geometry->width) : nullptr;
  j["height"] = info.geometry ? nlohmann::ordered_json(info.geometry->height) : nullptr;
  j["events"] = stats.count();
  j["on"] = stats.on();
  j["off"] = stats.off();
  j["t_first_us"] = any ? nlohmann::ordered_json(stats.t_first_us()) : nullptr;
  j["t_last_us"] = any ? nlohmann::ordered_json(stats.t_last_us()) : nullptr;
  j["x_min"] = any ? nlohmann::ordered_json(stats.x_min()) : nullptr;
  j["x_max"] = any ? nlohmann::ordered_json(stats.x_max()) : nullptr;
  j["y_min"] = any ? nlohmann::ordered_json(stats.y_min()) : nullptr;
  j["y_max"] = any ? nlohmann::ordered_json(stats.y_max()) : nullptr;
  j["triggers"] = triggers;
  return j;
}

void print_text(const std::string& file, const io::FileInfo& info, const io::ReadCounters& counters,
                const EventStatistics& stats, std::uint64_t triggers) {
  const auto row = [](const char* label, const std::string& value) {
    std::printf("%-12s %s\n", label, value.c_str());
  };
  row("file", file);
  row("format", std::string(io::describe(info.format)) + " [" +
                    std::string(io::to_string(info.format)) + "]");
  row("sensor", info.geometry ? std::to_string(info.geometry->width) + " x " +
                                    std::to_string(info.geometry->height)
                              : std::string("not stated"));
  if (!info.camera.empty()) row("camera", info.camera);
  if (!info.recording_date.empty()) row("recorded", info.recording_date);
  if (!info.topic.empty())
    row("topic", info.topic + (info.encoding.empty() ? "" : " (" + info.encoding + ")"));
  row("events", with_separators(stats.count()) + "  (ON " + with_separators(stats.on()) + ", OFF " +
                    with_separators(stats.off()) + ")");
  if (stats.count() > 0) {
    const double span_s =
        (static_cast<double>(stats.t_last_us()) - static_cast<double>(stats.t_first_us())) * 1e-6;
    char span[64];
    std::snprintf(span, sizeof span, "%.6f s", span_s);
    row("time", std::to_string(stats.t_first_us()) + " .. " + std::to_string(stats.t_last_us()) +
                    " us  (" + span + ")");
    row("x range", std::to_string(stats.x_min()) + " .. " + std::to_string(stats.x_max()));
    row("y range", std::to_string(stats.y_min()) + " .. " + std::to_string(stats.y_max()));
    char rate[64];
    std::snprintf(rate, sizeof rate, "%.3f M events/s", stats.rate_hz() * 1e-6);
    row("event rate", rate);
  }
  row("triggers", with_separators(triggers));
  if (counters.packets > 0) row("packets", with_separators(counters.packets));
  if (counters.time_high_words > 0)
    row("time words", with_separators(counters.time_high_words) + " TIME_HIGH");
  if (counters.frame_packets + counters.imu_packets + counters.trigger_packets +
          counters.other_packets >
      0) {
    row("other data", with_separators(counters.frame_packets) + " frame, " +
                          with_separators(counters.imu_packets) + " IMU, " +
                          with_separators(counters.trigger_packets) + " trigger, " +
                          with_separators(counters.other_packets) + " other packets/records");
  }
  const std::string skips = describe_skips(counters, info);
  row("skipped", skips.empty() ? std::string("nothing") : skips);
}

/// One file: its JSON object (with its name first when `named`) or its text block.
void describe(const std::string& file, const InfoArguments& args, bool named, bool progress_bar) {
  const std::unique_ptr<io::EventReader> reader =
      io::open_event_reader(file, args.reader.options());
  EventStatistics stats;
  std::uint64_t triggers = 0;
  std::optional<ProgressBar> progress;
  if (progress_bar) progress.emplace("reading");
  while (const auto batch = reader->next()) {
    stats.add(batch->events);
    triggers += batch->triggers.size();
    if (progress) progress->update(reader->bytes_consumed(), reader->bytes_total());
  }
  if (progress) progress->finish();
  if (args.json) {
    nlohmann::ordered_json j;
    if (named) j["file"] = file;
    j.update(info_json(reader->info(), stats, triggers));
    std::cout << j.dump() << '\n';
    warn_skips(file, reader->counters(), reader->info());
  } else {
    print_text(file, reader->info(), reader->counters(), stats, triggers);
  }
}

void run_info(const InfoArguments& args) {
  if (args.files.size() == 1) {
    describe(args.files.front(), args, false, true);
    return;
  }
  // A survey of many files: each in the order given (JSON: one object a line, its file first),
  // a file that cannot be read is an error line and, with --json, {"file", "error"}; the others
  // go on, and the exit code says whether any failed.
  std::size_t failed = 0;
  ProgressBar progress("files");
  for (std::size_t i = 0; i < args.files.size(); ++i) {
    const std::string& file = args.files[i];
    try {
      if (!args.json && i > 0) std::cout << '\n';
      describe(file, args, true, false);
    } catch (const Error& e) {
      ++failed;
      std::cout.flush();
      std::cerr << "evmocap: error: " << e.what() << '\n';
      if (args.json)
        std::cout << nlohmann::ordered_json{{"file", file}, {"error", e.what()}}.dump() << '\n';
    }
    progress.update(i + 1, args.files.size());
  }
  progress.finish();
  if (failed > 0)
    throw Error(std::to_string(failed) + " of " + std::to_string(args.files.size()) +
                " files could not be read");
}

}  // namespace

void register_info(CLI::App& app) {
  auto args = std::make_shared<InfoArguments>();
  CLI::App* command = app.add_subcommand(
      "info", "Describe event files: format, sensor, counts, time and pixel ranges");
  command->add_option("files", args->files, "Event files (any supported format), one or more")
      ->required();
  command->add_flag("--json", args->json,
                    "Print one JSON object: format, width, height, events, on, off, t_first_us, "
                    "t_last_us, x_min, x_max, y_min, y_max, triggers (several files: one a "
                    "line, each with its file first)");
  add_reader_options(*command, args->reader);
  command->callback([args] { run_info(*args); });
}

}  // namespace evmocap::cli
