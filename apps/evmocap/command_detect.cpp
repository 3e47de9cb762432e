// evmocap detect EVENTS --camera CAM.yaml --out DIR: marker-less drones, one box per drone per
// window.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/core/event_slicing.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/text_file.hpp>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv_line.hpp"
#include "detector_run.hpp"
#include "output_folder.hpp"
#include "progress.hpp"
#include "reader_options.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

struct DetectArguments {
  DetectorArguments detector;
  std::string out;
  bool force{false};
};

void run_detect(const DetectArguments& args) {
  DetectorRun detection(args.detector);
  StagingFolder staging(args.out, args.force);
  const std::filesystem::path dir = staging.path();
  io::TextFileWriter csv(dir / "detections.csv");
  csv.write("t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,votes\n");
  double writing_s = 0.0;
  const DetectorRunStats stats = detection.run(
      [&](std::int64_t t_end_us, std::span<const detect::Detection> boxes) {
        const auto write_start = std::chrono::steady_clock::now();
        for (const detect::Detection& d : boxes) write_detection(csv, t_end_us, d);
        writing_s +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
      },
      writing_s);
  csv.close();
  write_detector_summary(dir / "summary.json", stats, args.detector.window_ms);
  staging.commit();
  std::cout << "detected " << with_separators(stats.detections) << " boxes in "
            << with_separators(stats.windows) << " windows of " << with_separators(stats.events)
            << " events (" << static_cast<double>(stats.events) / stats.processing_s / 1e6
            << " M events/s) -> " << args.out << "\n";
}

}  // namespace

void register_detect(CLI::App& app) {
  auto args = std::make_shared<DetectArguments>();
  CLI::App* command =
      app.add_subcommand("detect", "Detect drones without markers: one box per drone per window");
  add_detector_options(*command, args->detector);
  command->add_option("--out", args->out, "Output folder (written completely or not at all)")
      ->required();
  command->add_flag("--force", args->force, "Replace a non-empty output folder");
  command->callback([args] { run_detect(*args); });
}

}  // namespace evmocap::cli
