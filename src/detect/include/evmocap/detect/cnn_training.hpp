#pragma once

/// @file
/// Training the CNN detector (library evmocap::detect_cnn): frames and their true boxes in,
/// a model file out. Seeded and deterministic on one thread; Adam with a cosine learning rate,
/// random flips, shifts, gains and noise, validation precision and recall at IoU 0.5 after
/// every epoch, the best epoch's weights kept and training stopped when it has not improved for
/// `patience` epochs.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/core/image_box.hpp>
#include <evmocap/detect/cnn_dataset.hpp>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace evmocap::detect {

struct CnnTrainingConfig {
  int epochs{30};
  int batch{16};
  double learning_rate{2e-3};
  double weight_decay{1e-4};
  std::uint64_t seed{1};
  int patience{5};             ///< epochs without a better validation F1 before stopping
  std::int64_t max_steps{-1};  ///< stop after this many steps in all (-1: no limit)
  int threads{2};
  int width{24};  ///< the network's first-layer channels
  /// A model to start from (fine-tuning): its weights, and its width instead of `width`; its
  /// sensor, downscale and window must be the data's. Empty: random weights.
  std::filesystem::path init_model{};
  double min_score{0.3};            ///< for the validation figures
  std::string training_json{"{}"};  ///< stored in the model's header
};

struct CnnEpochReport {
  int epoch{0};
  double loss{0.0};
  double precision{0.0};
  double recall{0.0};
  double f1{0.0};
  double seconds{0.0};
  bool best{false};
};

struct CnnTrainingProgress {
  int epoch{0};
  int epochs{0};
  std::int64_t step{0};  ///< within the epoch
  std::int64_t steps{0};
  double loss{0.0};  ///< running mean over the epoch
};

struct CnnTrainingReport {
  std::vector<CnnEpochReport> epochs;
  int best_epoch{0};
  std::int64_t steps{0};
  std::int64_t parameters{0};
  double seconds{0.0};
  bool stopped_early{false};
};

/// @brief Trains a network on `train`, scores it on `validation` after each epoch, and writes the
/// best epoch's model to `model_path` (written again whenever an epoch beats the ones before).
/// @throws ConfigError for empty or mismatched datasets, settings out of range, or an init_model
/// made for other frames; IoError when the model cannot be read or written; FormatError for an
/// init_model that is not one.
CnnTrainingReport train_cnn_detector(
    const CnnDataset& train, const CnnDataset& validation, const CnnTrainingConfig& config,
    const std::filesystem::path& model_path,
    const std::function<void(const CnnTrainingProgress&)>& on_progress = {},
    const std::function<void(const CnnEpochReport&)>& on_epoch = {});

}  // namespace evmocap::detect
