#pragma once

// The CNN detector's library, loaded with dlopen the first time a CNN is asked for (internal
// to detect): libtorch adds some 150 MB of resident memory and a slower start to any program that
// links it, which every other evmocap command would pay. The library (evmocap_detect_cnn, a
// module built from src/detect/cnn) gives one table of functions; each may throw evmocap's
// errors, which cross the boundary as any C++ exception (one toolchain, never unloaded).

#include <cstdint>
#include <evmocap/core/image_box.hpp>
#include <evmocap/detect/cnn_input.hpp>
#include <evmocap/detect/cnn_model_file.hpp>
#include <evmocap/detect/cnn_training.hpp>
#include <filesystem>
#include <functional>
#include <vector>

namespace evmocap::detect::plugin {

inline constexpr int kApiVersion = 1;

struct Model;  // the library's: a header and its network

struct Api {
  int version{kApiVersion};
  Model* (*load)(const std::filesystem::path& path);
  void (*release)(Model* model);
  const CnnModelHeader& (*header)(const Model& model);
  std::int64_t (*parameters)(const Model& model);
  void (*set_threads)(int threads);
  /// The frame's boxes scoring at least `min_score`, into `boxes` (cleared first).
  void (*detect)(Model& model, const CnnFrame& frame, double min_score,
                 std::vector<ScoredBox>& boxes);
  CnnTrainingReport (*train)(const CnnDataset& train, const CnnDataset& validation,
                             const CnnTrainingConfig& config,
                             const std::filesystem::path& model_path,
                             const std::function<void(const CnnTrainingProgress&)>& on_progress,
                             const std::function<void(const CnnEpochReport&)>& on_epoch);
};

/// @return the loaded library's table. @throws ConfigError("--detector") when this evmocap was
/// built without libtorch or the library cannot be loaded.
const Api& api();

}  // namespace evmocap::detect::plugin

extern "C" const evmocap::detect::plugin::Api* evmocap_detect_cnn_api();
