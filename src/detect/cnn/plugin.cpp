// The CNN detector's library (a module loaded by detect's cnn_plugin.cpp): models loaded into
// libtorch networks, one window's forward pass and peaks, and training.

#include <evmocap/core/error.hpp>

#include "../src/cnn_plugin.hpp"
#include "network.hpp"

namespace evmocap::detect {
namespace plugin {

struct Model {
  CnnModelHeader header;
  cnn::CentreNetLite network{nullptr};
};

}  // namespace plugin

namespace cnn {

CnnTrainingReport train(const CnnDataset& train, const CnnDataset& validation,
                        const CnnTrainingConfig& config, const std::filesystem::path& model_path,
                        const std::function<void(const CnnTrainingProgress&)>& on_progress,
                        const std::function<void(const CnnEpochReport&)>& on_epoch);

}  // namespace cnn

namespace {

plugin::Model* load(const std::filesystem::path& path) {
  auto [header, network] = cnn::load_model(path);
  network->eval();
  return new plugin::Model{std::move(header), std::move(network)};
}

void release(plugin::Model* model) {
  delete model;
}

const CnnModelHeader& header(const plugin::Model& model) {
  return model.header;
}

std::int64_t parameters(const plugin::Model& model) {
  std::int64_t count = 0;
  for (const torch::Tensor& p : model.network->parameters()) count += p.numel();
  return count;
}

void set_threads(int threads) {
  torch::set_num_threads(threads);
}

void detect(plugin::Model& model, const CnnFrame& frame, double min_score,
            std::vector<ScoredBox>& boxes) {
  torch::NoGradGuard no_grad;
  const torch::Tensor input =
      torch::from_blob(const_cast<float*>(frame.values.data()),
                       {1, kCnnInputChannels, frame.height, frame.width}, torch::kFloat);
  const torch::Tensor output = model.network->forward(input);
  auto found = cnn::decode(output, model.header, min_score);
  boxes = std::move(found[0]);
}

CnnTrainingReport train(const CnnDataset& train, const CnnDataset& validation,
                        const CnnTrainingConfig& config, const std::filesystem::path& model_path,
                        const std::function<void(const CnnTrainingProgress&)>& on_progress,
                        const std::function<void(const CnnEpochReport&)>& on_epoch) {
  try {
    return cnn::train(train, validation, config, model_path, on_progress, on_epoch);
  } catch (const c10::Error& e) {
    std::string what = e.what_without_backtrace();
    if (const std::size_t line = what.find('\n'); line != std::string::npos) what.resize(line);
    throw Error("training failed in libtorch: " + what);
  }
}

const plugin::Api kApi{plugin::kApiVersion, load,        release, header,
                       parameters,          set_threads, detect,  train};

}  // namespace
}  // namespace evmocap::detect

extern "C" const evmocap::detect::plugin::Api* evmocap_detect_cnn_api() {
  return &evmocap::detect::kApi;
}
