// evmocap render EVENTS --out DIR --window 5ms: event frames as a PNG sequence and an MP4, with
// marker observations, estimated poses and ground truth drawn over them on request.
// evmocap spectrum EVENTS --out FILE.png: the per-pixel transition frequency histogram.

#include <charconv>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/event_image.hpp>
#include <evmocap/eval/video.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/marker_yaml.hpp>
#include <evmocap/io/observations_csv.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/markers/transitions.hpp>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "commands.hpp"
#include "overlays.hpp"
#include "progress.hpp"
#include "reader_options.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

/// "5ms", "200us", "0.5s" or a bare number of seconds, in microseconds.
std::int64_t parse_duration_us(const std::string& text, const std::string& option) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  const std::string unit(end, text.data() + text.size());
  double scale = 0.0;
  if (unit.empty() || unit == "s")
    scale = 1e6;
  else if (unit == "ms")
    scale = 1e3;
  else if (unit == "us")
    scale = 1.0;
  if (error != std::errc() || scale == 0.0 || !std::isfinite(value) || value < 0.0)
    throw ConfigError(option, "expected a duration like 5ms, 200us or 0.5s, not '" + text + "'");
  return static_cast<std::int64_t>(std::llround(value * scale));
}

struct RenderArguments {
  std::string input;
  std::string out;
  std::string window{"10ms"};
  std::string start{"0s"};
  std::string every{};
  int frames{10};
  int scale{0};
  std::string observations;
  std::vector<std::string> poses;
  std::vector<std::string> truths;
  std::vector<std::string> boxes;
  std::string camera;
  std::string markers;
  double fps{25.0};
  bool no_mp4{false};
  ReaderArguments reader;
};

Overlays load_overlays(const RenderArguments& args) {
  Overlays o;
  for (const std::string& file : args.boxes) {
    std::vector<ScoredBox> boxes = read_boxes_to_draw(file);
    o.boxes.insert(o.boxes.end(), boxes.begin(), boxes.end());
  }
  std::stable_sort(o.boxes.begin(), o.boxes.end(),
                   [](const ScoredBox& a, const ScoredBox& b) { return a.t_us < b.t_us; });
  const bool wanted = !args.observations.empty() || !args.poses.empty() || !args.truths.empty();
  if (!wanted) return o;
  if (args.markers.empty())
    throw ConfigError("--markers", "overlays need the marker model (--markers MARKERS.yaml)");
  o.model = io::read_marker_yaml(args.markers);
  if (!args.observations.empty()) {
    o.observations = io::read_observations_csv(args.observations, o.model);
    std::stable_sort(
        o.observations.begin(), o.observations.end(),
        [](const MarkerObservation& a, const MarkerObservation& b) { return a.t_us < b.t_us; });
  }
  if (!args.poses.empty() || !args.truths.empty()) {
    if (args.camera.empty())
      throw ConfigError("--camera", "projecting poses needs the camera (--camera CAM.yaml)");
    o.camera = io::read_camera_yaml(args.camera);
  }
  for (const std::string& file : args.poses)
    o.poses.push_back({io::read_tum(file), body_of_file(file, o.model, "--poses")});
  for (const std::string& file : args.truths)
    o.truths.push_back({io::read_tum(file), body_of_file(file, o.model, "--gt")});
  return o;
}

void run_render(const RenderArguments& args) {
  const std::int64_t window_us = parse_duration_us(args.window, "--window");
  if (window_us <= 0) throw ConfigError("--window", "must be > 0");
  const std::int64_t start_us = parse_duration_us(args.start, "--start");
  const std::int64_t every_us =
      args.every.empty() ? window_us : parse_duration_us(args.every, "--every");
  if (every_us <= 0) throw ConfigError("--every", "must be > 0");
  if (args.frames <= 0) throw ConfigError("--frames", "must be > 0");
  const auto reader = io::open_event_reader(args.input, args.reader.options());
  auto batch = reader->next();
  const auto geometry = reader->info().geometry;
  if (!geometry)
    throw ConfigError("--geometry", "the file states no sensor size; give --geometry", args.input);
  const int scale =
      args.scale > 0 ? args.scale : std::max(1, 512 / std::max<int>(geometry->width, 1));
  if (!(args.fps > 0.0)) throw ConfigError("--fps", "must be > 0");
  const Overlays overlays = load_overlays(args);
  std::filesystem::create_directories(args.out);
  eval::EventFrame frame(*geometry);
  std::int64_t t0_us = 0;
  bool have_t0 = false;
  int written = 0;
  std::int64_t frame_begin = 0;
  std::unique_ptr<eval::Mp4Writer> video;
  const std::filesystem::path video_path = std::filesystem::path(args.out) / "render.mp4";
  const auto flush = [&] {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", written);
    eval::RgbImage picture = frame.draw(scale);
    if (overlays.any())
      draw_overlays(picture, overlays, frame_begin, frame_begin + window_us, scale);
    picture = eval::with_caption(picture, "t = " + std::to_string((frame_begin - t0_us) / 1000) +
                                              " ms, " + args.window + ", " +
                                              with_separators(frame.events()) + " events");
    eval::write_png(picture, std::filesystem::path(args.out) / name);
    if (!args.no_mp4) {
      if (!video)
        video =
            std::make_unique<eval::Mp4Writer>(video_path, picture.width, picture.height, args.fps);
      video->write(picture);
    }
    frame.clear();
    ++written;
  };
  for (; batch && written < args.frames; batch = reader->next()) {
    for (const Event& e : batch->events) {
      if (!have_t0) {
        t0_us = e.t_us;
        have_t0 = true;
        frame_begin = t0_us + start_us;
      }
      while (written < args.frames && e.t_us >= frame_begin + every_us) {
        flush();
        frame_begin += every_us;
      }
      if (written >= args.frames) break;
      if (e.t_us >= frame_begin && e.t_us < frame_begin + window_us) frame.add({&e, 1});
    }
  }
  if (written < args.frames && frame.events() > 0) flush();
  if (video) video->close();
  std::cout << "wrote " << written << " frames to " << args.out
            << (video ? " and render.mp4 (" + video->codec() + ")" : std::string()) << "\n";
}

struct SpectrumArguments {
  std::string input;
  std::string out;
  double bin_hz{10.0};
  double max_hz{2500.0};
  std::string marks;
  ReaderArguments reader;
};

void run_spectrum(const SpectrumArguments& args) {
  if (!(args.bin_hz > 0.0) || !(args.max_hz > args.bin_hz))
    throw ConfigError("--bin-hz", "need 0 < --bin-hz < --max-hz");
  const auto reader = io::open_event_reader(args.input, args.reader.options());
  auto batch = reader->next();
  const auto geometry = reader->info().geometry;
  if (!geometry)
    throw ConfigError("--geometry", "the file states no sensor size; give --geometry", args.input);
  markers::TransitionDetector detector(*geometry);
  markers::FrequencyHistogram histogram(args.bin_hz, args.max_hz);
  ProgressBar progress("reading");
  for (; batch; batch = reader->next()) {
    detector.add(batch->events, [&](const markers::Transition& t) { histogram.add(t); });
    progress.update(reader->bytes_consumed(), reader->bytes_total());
  }
  progress.finish();
  std::vector<double> x;
  std::vector<double> y;
  std::string csv = "frequency_hz,transitions\n";
  for (std::size_t i = 0; i < histogram.counts().size(); ++i) {
    x.push_back(static_cast<double>(i) * histogram.bin_hz());
    y.push_back(static_cast<double>(histogram.counts()[i]));
    csv +=
        std::to_string(histogram.centre_hz(i)) + "," + std::to_string(histogram.counts()[i]) + "\n";
  }
  std::vector<double> marks;
  std::size_t start = 0;
  while (start < args.marks.size()) {
    const std::size_t comma = std::min(args.marks.find(',', start), args.marks.size());
    try {
      marks.push_back(std::stod(args.marks.substr(start, comma - start)));
    } catch (const std::exception&) {
      throw ConfigError("--marks", "expected numbers separated by commas");
    }
    start = comma + 1;
  }
  eval::write_png(eval::draw_bar_chart(x, y,
                                       "Per-pixel transition frequencies: " +
                                           std::filesystem::path(args.input).filename().string(),
                                       "frequency (Hz)", "transitions", marks),
                  args.out);
  std::filesystem::path csv_path = args.out;
  csv_path.replace_extension(".csv");
  io::write_text_file(csv_path, csv);
  std::cout << "wrote " << args.out << " and " << csv_path.string() << "\n";
}

}  // namespace

void register_render(CLI::App& app) {
  auto args = std::make_shared<RenderArguments>();
  CLI::App* command = app.add_subcommand(
      "render", "Draw event frames as PNG images and an MP4, optionally with overlays");
  command->add_option("input", args->input, "Event file")->required();
  command->add_option("--out", args->out, "Folder for frame_NNNNN.png and render.mp4")->required();
  command->add_option("--window", args->window, "Events per frame, e.g. 5ms (default 10ms)");
  command->add_option("--start", args->start, "Time of the first frame after the first event");
  command->add_option("--every", args->every, "Time between frame starts (default: --window)");
  command->add_option("--frames", args->frames, "Number of frames (default 10)");
  command->add_option("--scale", args->scale,
                      "Screen pixels per sensor pixel (default: ~512 wide)");
  command->add_option("--observations", args->observations,
                      "Draw marker observations (CSV t_s,body,marker,u_px,v_px) as rings");
  command->add_option("--poses", args->poses,
                      "Draw a body's LEDs at these poses (TUM, <body>.tum; repeatable) as crosses");
  command->add_option("--gt", args->truths,
                      "Draw a body's LEDs at its true poses (TUM; repeatable) as squares");
  command->add_option(
      "--boxes", args->boxes,
      "detections.csv, tracks.csv or gt/boxes.csv to draw (tracks with id and trail); "
      "may repeat");
  command->add_option("--camera", args->camera, "Camera calibration, to project --poses and --gt");
  command->add_option("--markers", args->markers, "Marker model, for the overlays");
  command->add_option("--fps", args->fps, "Frames per second of render.mp4 (default 25)");
  command->add_flag("--no-mp4", args->no_mp4, "Write the PNG frames only");
  add_reader_options(*command, args->reader);
  command->callback([args] { run_render(*args); });

  auto spectrum = std::make_shared<SpectrumArguments>();
  CLI::App* spectrum_command = app.add_subcommand(
      "spectrum", "Histogram of per-pixel transition frequencies (how blinking LEDs show up)");
  spectrum_command->add_option("input", spectrum->input, "Event file")->required();
  spectrum_command->add_option("--out", spectrum->out, "PNG to write (a CSV is written beside it)")
      ->required();
  spectrum_command->add_option("--bin-hz", spectrum->bin_hz, "Bin width (default 10 Hz)");
  spectrum_command->add_option("--max-hz", spectrum->max_hz, "Highest frequency (default 2500 Hz)");
  spectrum_command->add_option("--marks", spectrum->marks, "Frequencies to mark, e.g. 740,1030");
  add_reader_options(*spectrum_command, spectrum->reader);
  spectrum_command->callback([spectrum] { run_spectrum(*spectrum); });
}

}  // namespace evmocap::cli
