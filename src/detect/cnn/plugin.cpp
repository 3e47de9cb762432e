// The CNN detector's library (a module loaded by detect's cnn_plugin.cpp): models loaded into
// libtorch networks, one window's forward pass and peaks, and training.

#include <evmocap/core/error.hpp>
#include <fstream>
#include <iterator>
#include <sstream>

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
  std::ifstream file(path, std::ios::binary);
  if (!file) throw IoError("cannot open the model", path.string());
  const std::string bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  if (file.bad()) throw IoError("cannot read the model", path.string());
  std::size_t weights_offset = 0;
  CnnModelHeader header = parse_cnn_model_header(bytes, path.string(), weights_offset);
  if (header.input_channels != kCnnInputChannels)
    throw FormatError("the model takes " + std::to_string(header.input_channels) +
                          " input channels; this evmocap makes " +
                          std::to_string(kCnnInputChannels),
                      path.string(), 0);
  cnn::CentreNetLite network(header.input_channels, header.width);
  // libtorch's load takes a stored tensor of any shape: the shapes are checked after it.
  std::vector<std::vector<std::int64_t>> shapes;
  for (const auto& item : network->named_parameters()) shapes.push_back(item.value().sizes().vec());
  for (const auto& item : network->named_buffers()) shapes.push_back(item.value().sizes().vec());
  try {
    std::istringstream weights(bytes.substr(weights_offset));
    torch::serialize::InputArchive archive;
    archive.load_from(weights);
    network->load(archive);
  } catch (const c10::Error& e) {
    std::string what = e.what_without_backtrace();
    if (const std::size_t line = what.find('\n'); line != std::string::npos) what.resize(line);
    throw FormatError("the model's weights cannot be read: " + what, path.string(), weights_offset);
  }
  std::size_t index = 0;
  bool fits = true;
  for (const auto& item : network->named_parameters())
    fits = fits && item.value().sizes().vec() == shapes[index++];
  for (const auto& item : network->named_buffers())
    fits = fits && item.value().sizes().vec() == shapes[index++];
  if (!fits)
    throw FormatError("the model's weights do not fit the network its header describes (width " +
                          std::to_string(header.width) + ")",
                      path.string(), weights_offset);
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
