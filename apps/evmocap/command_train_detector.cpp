// evmocap train-detector --data DIR... --out MODEL: trains the CNN detector on the simulator's
// output (events and gt/boxes.csv), validating on recordings it does not train on.

#include <chrono>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_dataset.hpp>
#include <evmocap/detect/cnn_training.hpp>
#include <evmocap/io/boxes_csv.hpp>
#include <evmocap/io/camera_yaml.hpp>
#include <evmocap/io/text_file.hpp>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "detector_run.hpp"
#include "event_feed.hpp"
#include "progress.hpp"
#include "reader_options.hpp"
#include "reporting.hpp"

namespace evmocap::cli {
namespace {

namespace fs = std::filesystem;

struct TrainArguments {
  std::vector<std::string> data;
  std::vector<std::string> validation;
  std::string out;
  std::string init;
  detect::CnnTrainingConfig training;
  int downscale{4};
  double window_ms{20.0};
  double stride_ms{10.0};
  bool force{false};
};

#ifndef EVMOCAP_WITH_TORCH
void run_train(const TrainArguments&) {
  throw ConfigError("train-detector",
                    "this evmocap was built without libtorch (EVMOCAP_WITH_TORCH=OFF)");
}
#else
/// The events file of a simulator's output folder: its one `events.*`.
fs::path events_file_in(const fs::path& dir) {
  std::vector<fs::path> found;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(dir, error))
    if (entry.is_regular_file() && entry.path().stem() == "events") found.push_back(entry.path());
  if (error) throw IoError("cannot list the folder: " + error.message(), dir.string());
  if (found.size() != 1)
    throw ConfigError("--data", "'" + dir.string() + "' must hold one events.* file (it holds " +
                                    std::to_string(found.size()) +
                                    "); give the folders `evmocap simulate` writes");
  return found[0];
}

/// Adds one simulator output folder's windows to `dataset`. @return the windows added.
std::size_t add_recording(detect::CnnDataset& dataset, const fs::path& dir,
                          const TrainArguments& args) {
  const fs::path events = events_file_in(dir);
  const fs::path camera_file = dir / "camera.yaml";
  const fs::path boxes_file = dir / "gt" / "boxes.csv";
  const CameraModel camera = io::read_camera_yaml(camera_file);
  const std::vector<TruthBox> truths = io::read_truth_boxes_csv(boxes_file);
  std::int64_t reorder_us = 0;
  const std::unique_ptr<io::EventReader> reader = open_events(events.string(), {}, reorder_us);
  std::optional<io::EventBatchView> first = reader->next();
  detect::CnnInputConfig input;
  input.sensor = camera_sensor(camera, *reader, camera_file.string());
  input.downscale = args.downscale;
  input.window_us = window_us_of(args.window_ms);
  // Windows every --stride-ms: one builder per phase of the window.
  const std::int64_t stride_us = window_us_of(args.stride_ms);
  if (stride_us > input.window_us) throw ConfigError("--stride-ms", "must be at most --window-ms");
  std::vector<std::unique_ptr<detect::CnnDatasetBuilder> > builders;
  for (std::int64_t phase_us = 0; phase_us < input.window_us; phase_us += stride_us) {
    input.phase_us = phase_us;
    builders.push_back(std::make_unique<detect::CnnDatasetBuilder>(dataset, input, truths));
  }
  ProgressBar progress("reading " + dir.filename().string());
  feed_events(*reader, std::move(first), input.sensor, events.string(), camera_file.string(),
              progress, [&](EventSpan delivery, auto) {
                for (auto& builder : builders) builder->push(delivery);
              });
  std::size_t added = 0;
  for (auto& builder : builders) {
    builder->flush();
    added += builder->added();
  }
  progress.finish();
  return added;
}

detect::CnnDataset read_recordings(const std::vector<std::string>& dirs, const TrainArguments& args,
                                   const char* what) {
  detect::CnnDataset dataset;
  for (const std::string& dir : dirs) {
    const std::size_t added = add_recording(dataset, dir, args);
    std::cout << what << " " << dir << ": " << with_separators(added) << " windows\n";
  }
  return dataset;
}

std::size_t count_boxes(const detect::CnnDataset& dataset) {
  std::size_t boxes = 0;
  for (const detect::CnnSample& sample : dataset.samples) boxes += sample.boxes.size();
  return boxes;
}

void run_train(TrainArguments args) {
  if (args.validation.empty()) {
    if (args.data.size() < 2)
      throw ConfigError("--validation",
                        "is needed with a single --data folder (the model is scored on "
                        "recordings it does not train on)");
    args.validation.push_back(args.data.back());
    args.data.pop_back();
  }
  const fs::path out(args.out);
  if (fs::exists(out) && !args.force)
    throw ConfigError("--out", "'" + args.out + "' exists; --force replaces it");
  if (!out.parent_path().empty() && !fs::is_directory(out.parent_path()))
    throw ConfigError("--out", "the folder of '" + args.out + "' does not exist");
  if (!args.init.empty()) {
    if (!fs::is_regular_file(args.init))
      throw ConfigError("--init", "'" + args.init + "' is not a model file");
    args.training.init_model = args.init;
  }
  const auto start = std::chrono::steady_clock::now();
  const detect::CnnDataset train = read_recordings(args.data, args, "training on");
  const detect::CnnDataset validation = read_recordings(args.validation, args, "validating on");
  std::cout << "training: " << with_separators(train.samples.size()) << " windows, "
            << with_separators(count_boxes(train))
            << " drones; validation: " << with_separators(validation.samples.size()) << " windows, "
            << with_separators(count_boxes(validation)) << " drones\n";

  nlohmann::ordered_json training;
  training["data"] = args.data;
  training["validation"] = args.validation;
  training["seed"] = args.training.seed;
  training["epochs"] = args.training.epochs;
  training["batch"] = args.training.batch;
  training["learning_rate"] = args.training.learning_rate;
  if (!args.init.empty()) training["init"] = args.init;
  args.training.training_json = training.dump();

  ProgressBar progress("training");
  const detect::CnnTrainingReport report = detect::train_cnn_detector(
      train, validation, args.training, out,
      [&](const detect::CnnTrainingProgress& p) {
        auto total = static_cast<std::uint64_t>(p.steps * p.epochs);
        if (args.training.max_steps >= 0)
          total = std::min(total, static_cast<std::uint64_t>(args.training.max_steps));
        progress.update(static_cast<std::uint64_t>((p.epoch - 1) * p.steps + p.step), total);
      },
      [&](const detect::CnnEpochReport& e) {
        progress.finish();
        std::cout << "epoch " << e.epoch << "/" << args.training.epochs << ": loss " << std::fixed
                  << std::setprecision(3) << e.loss << ", validation precision " << e.precision
                  << " recall " << e.recall << " F1 " << e.f1 << std::defaultfloat << " ("
                  << std::lround(e.seconds) << " s)" << (e.best ? ", best so far" : "") << "\n"
                  << std::flush;
      });
  progress.finish();
  if (report.best_epoch == 0) throw Error("training made no epoch", args.out);

  nlohmann::ordered_json summary;
  summary["model"] = args.out;
  summary["parameters"] = report.parameters;
  summary["steps"] = report.steps;
  summary["best_epoch"] = report.best_epoch;
  summary["stopped_early"] = report.stopped_early;
  summary["training_s"] = report.seconds;
  summary["total_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary["training_windows"] = train.samples.size();
  summary["validation_windows"] = validation.samples.size();
  summary["config"] = training;
  nlohmann::ordered_json epochs = nlohmann::ordered_json::array();
  for (const detect::CnnEpochReport& e : report.epochs)
    epochs.push_back({{"epoch", e.epoch},
                      {"loss", e.loss},
                      {"precision", e.precision},
                      {"recall", e.recall},
                      {"f1", e.f1},
                      {"seconds", e.seconds}});
  summary["epochs"] = epochs;
  io::write_text_file(out.string() + ".json", summary.dump(2) + "\n");
  const detect::CnnEpochReport& best =
      report.epochs[static_cast<std::size_t>(report.best_epoch - 1)];
  std::cout << "trained " << with_separators(static_cast<std::uint64_t>(report.parameters))
            << " parameters in " << with_separators(static_cast<std::uint64_t>(report.steps))
            << " steps (" << std::lround(report.seconds) << " s); epoch " << report.best_epoch
            << " kept: validation precision " << std::fixed << std::setprecision(3)
            << best.precision << ", recall " << best.recall << std::defaultfloat << " -> "
            << args.out << "\n";
}
#endif

}  // namespace

void register_train_detector(CLI::App& app) {
  auto args = std::make_shared<TrainArguments>();
  CLI::App* command = app.add_subcommand(
      "train-detector", "Train the CNN detector on the simulator's output (events, gt/boxes.csv)");
  command->add_option("--data", args->data, "Folders `evmocap simulate` wrote, to train on")
      ->required();
  command->add_option("--validation", args->validation,
                      "Folders to score each epoch on (default: the last --data folder)");
  command->add_option("--out", args->out, "The model file to write (and MODEL.json, its report)")
      ->required();
  command->add_option("--epochs", args->training.epochs, "Passes over the data (default 30)");
  command->add_option("--batch", args->training.batch, "Windows per step (default 16)");
  command->add_option("--learning-rate", args->training.learning_rate,
                      "Peak learning rate of AdamW (default 0.002)");
  command->add_option("--seed", args->training.seed, "Seed of every random draw (default 1)");
  command->add_option("--patience", args->training.patience,
                      "Stop after this many epochs without a better validation F1 (default 5)");
  command->add_option("--max-steps", args->training.max_steps,
                      "Stop after this many steps in all (default: no limit)");
  command->add_option("--threads", args->training.threads, "Threads (default 2)");
  command->add_option("--width", args->training.width,
                      "Channels of the network's first layer (default 24: 430,000 parameters)");
  command->add_option("--init", args->init,
                      "Start from this model's weights (fine-tuning; its width replaces --width)");
  command->add_option("--downscale", args->downscale,
                      "Input cells of N x N pixels (default 4: 160 x 120 for VGA)");
  command->add_option("--window-ms", args->window_ms, "Window length (default 20 ms)");
  command->add_option("--stride-ms", args->stride_ms,
                      "A window every S ms (default 10: windows overlap by half)");
  command->add_flag("--force", args->force, "Replace an existing model file");
  command->callback([args] { run_train(*args); });
}

}  // namespace evmocap::cli
