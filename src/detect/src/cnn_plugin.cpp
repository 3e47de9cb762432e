#include "cnn_plugin.hpp"

#include <dlfcn.h>

#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_detector.hpp>
#include <string>

namespace evmocap::detect {
namespace plugin {

const Api& api() {
  static const Api* const loaded = []() -> const Api* {
    const std::string path = EVMOCAP_CNN_PLUGIN_PATH;
    if (path.empty())
      throw ConfigError("detector",
                        "this evmocap was built without libtorch (EVMOCAP_WITH_TORCH=OFF): "
                        "the rotor detector needs no model");
    void* library = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (library == nullptr)
      throw ConfigError("detector",
                        std::string("cannot load the CNN detector's library: ") + dlerror());
    const auto entry = reinterpret_cast<const Api* (*)()>(dlsym(library, "evmocap_detect_cnn_api"));
    if (entry == nullptr || entry()->version != kApiVersion)
      throw ConfigError("detector", "'" + path + "' is not this evmocap's CNN detector library");
    return entry();
  }();
  return *loaded;
}

}  // namespace plugin

class CnnModel {
 public:
  explicit CnnModel(plugin::Model* handle) : handle_(handle) {}
  ~CnnModel() { plugin::api().release(handle_); }
  CnnModel(const CnnModel&) = delete;
  CnnModel& operator=(const CnnModel&) = delete;
  [[nodiscard]] plugin::Model& handle() const { return *handle_; }

 private:
  plugin::Model* handle_;
};

std::shared_ptr<CnnModel> load_cnn_model(const std::filesystem::path& path) {
  return std::make_shared<CnnModel>(plugin::api().load(path));
}

const CnnModelHeader& model_header(const CnnModel& model) {
  return plugin::api().header(model.handle());
}

std::int64_t model_parameters(const CnnModel& model) {
  return plugin::api().parameters(model.handle());
}

namespace {

CnnInputConfig input_config(const CnnModelHeader& header, const CnnDetectorConfig& config) {
  if (config.sensor != header.sensor)
    throw ConfigError("model", "the model takes a " + std::to_string(header.sensor.width) + " x " +
                                   std::to_string(header.sensor.height) +
                                   " sensor; the camera is " + std::to_string(config.sensor.width) +
                                   " x " + std::to_string(config.sensor.height));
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
  plugin::api().set_threads(config_.threads);
}

CnnDetector::~CnnDetector() = default;

void CnnDetector::detect(const CnnFrame& frame) {
  plugin::api().detect(model_->handle(), frame, config_.min_score, boxes_);
  detections_.clear();
  for (const ScoredBox& box : boxes_) {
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

CnnTrainingReport train_cnn_detector(
    const CnnDataset& train, const CnnDataset& validation, const CnnTrainingConfig& config,
    const std::filesystem::path& model_path,
    const std::function<void(const CnnTrainingProgress&)>& on_progress,
    const std::function<void(const CnnEpochReport&)>& on_epoch) {
  return plugin::api().train(train, validation, config, model_path, on_progress, on_epoch);
}

}  // namespace evmocap::detect
