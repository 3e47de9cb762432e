#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_detector.hpp>
#include <fstream>
#include <iterator>
#include <sstream>

#include "network.hpp"

namespace evmocap::detect {

class CnnModel {
 public:
  CnnModel(CnnModelHeader header, cnn::CentreNetLite network)
      : header_(std::move(header)), network_(std::move(network)) {}
  [[nodiscard]] const CnnModelHeader& header() const { return header_; }
  [[nodiscard]] cnn::CentreNetLite& network() { return network_; }

 private:
  CnnModelHeader header_;
  cnn::CentreNetLite network_;
};

std::shared_ptr<CnnModel> load_cnn_model(const std::filesystem::path& path) {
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
  return std::make_shared<CnnModel>(std::move(header), std::move(network));
}

const CnnModelHeader& model_header(const CnnModel& model) {
  return model.header();
}

std::int64_t model_parameters(const CnnModel& model) {
  std::int64_t count = 0;
  for (const torch::Tensor& p : const_cast<CnnModel&>(model).network()->parameters())
    count += p.numel();
  return count;
}

namespace {

CnnInputConfig input_config(const CnnModelHeader& header, const CnnDetectorConfig& config) {
  if (config.sensor != header.sensor)
    throw ConfigError("--model", "the model takes a " + std::to_string(header.sensor.width) +
                                     " x " + std::to_string(header.sensor.height) +
                                     " sensor; the camera is " +
                                     std::to_string(config.sensor.width) + " x " +
                                     std::to_string(config.sensor.height));
  if (config.window_us < 0) throw ConfigError("window_us", "must be positive (0: the model's)");
  if (!(config.min_score > 0.0 && config.min_score <= 1.0))
    throw ConfigError("min_score", "must lie in (0, 1]");
  if (config.threads < 1 || config.threads > 256)
    throw ConfigError("threads", "must lie in [1, 256]");
  CnnInputConfig input;
  input.sensor = header.sensor;
  input.downscale = header.downscale;
  input.window_us = config.window_us == 0 ? header.window_us : config.window_us;
  return input;
}

}  // namespace

CnnDetector::CnnDetector(std::shared_ptr<CnnModel> model, CnnDetectorConfig config)
    : model_(std::move(model)),
      config_(config),
      input_(input_config(model_header(*model_), config)) {
  config_.window_us = input_.config().window_us;
  torch::set_num_threads(config_.threads);
}

CnnDetector::~CnnDetector() = default;

void CnnDetector::detect(const CnnFrame& frame) {
  detections_.clear();
  torch::NoGradGuard no_grad;
  const torch::Tensor input =
      torch::from_blob(const_cast<float*>(frame.values.data()),
                       {1, kCnnInputChannels, frame.height, frame.width}, torch::kFloat);
  const torch::Tensor output = model_->network()->forward(input);
  const auto boxes = cnn::decode(output, model_->header(), config_.min_score);
  for (const ScoredBox& box : boxes[0]) {
    Detection d;
    d.t_us = frame.t_end_us;
    d.x_min_px = box.box.x_min_px;
    d.y_min_px = box.box.y_min_px;
    d.x_max_px = box.box.x_max_px;
    d.y_max_px = box.box.y_max_px;
    d.score = box.score;
    detections_.push_back(d);
  }
}

}  // namespace evmocap::detect
