#include "cnn_plugin.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_detector.hpp>
#include <string>

namespace evmocap::detect {
namespace {
constexpr int kMinRotorBoxCells = 6;        // input cells: fewer are a hot pixel or an LED
constexpr double kRotorBoxMaxAspect = 1.5;  // a rotor cluster longer than wide is no drone
constexpr double kRotorFitMaxAspect = 1.3;  // rotor cells a small box is fitted to: about square
constexpr double kRotorFitMaxShare = 0.8;   // and less than this share of the box
constexpr double kRotorSpan = 0.5;  // of a box's width and height its rotor cells span at least
}  // namespace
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
  if (config.min_rotor_cells < 0) throw ConfigError("min_rotor_cells", "must be >= 0");
  if (!(config.max_overlap_iou > 0.0 && config.max_overlap_iou <= 1.0))
    throw ConfigError("max_overlap_iou", "must lie in (0, 1]");
  if (!(config.max_inside_share > 0.0 && config.max_inside_share <= 1.0))
    throw ConfigError("max_inside_share", "must lie in (0, 1]");
  if (!(config.min_rotor_votes_per_20ms >= 0.0))
    throw ConfigError("min_rotor_votes_per_20ms", "must be >= 0");
  if (!(config.rotor_fit_max_px >= 0.0))
    throw ConfigError("rotor_fit_max_px", "must be >= 0 (0: off)");
  if (!(config.rotor_box_min_score > 0.0 && config.rotor_box_min_score <= 1.0))
    throw ConfigError("rotor_box_min_score", "must lie in (0, 1] (1: off)");
  if (!(config.rotor_merge_gap_px >= 0.0 && config.rotor_merge_gap_px <= 1000.0))
    throw ConfigError("rotor_merge_gap_px", "must lie in [0, 1000]");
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
      input_(input_config(model_header(*model_), config)),
      hidden_(HiddenDronesConfig{config.sensor, config.keep_hidden_us}) {
  config_.window_us = input_.config().window_us;
  plugin::api().set_threads(config_.threads);
}

CnnDetector::~CnnDetector() = default;

void CnnDetector::detect(const CnnFrame& frame) {
  plugin::api().detect(model_->handle(), frame, config_.min_score, boxes_);
  detections_.clear();
  const double min_rotor_value = cnn_channel_value(config_.min_rotor_votes_per_20ms);
  const double margin_px = RotorDetectorConfig{}.margin_px;  // the blade tips' rim, as there
  const double cell_px =
      static_cast<double>(config_.sensor.width) / static_cast<double>(std::max(frame.width, 1));
  ImageBox rotor_extent{};
  const auto rotor_cells = [&](const ImageBox& b) {
    const int column_min = std::clamp(static_cast<int>(b.x_min_px / cell_px), 0, frame.width - 1);
    const int column_max =
        std::clamp(static_cast<int>(std::ceil(b.x_max_px / cell_px)) - 1, 0, frame.width - 1);
    const int row_min = std::clamp(static_cast<int>(b.y_min_px / cell_px), 0, frame.height - 1);
    const int row_max =
        std::clamp(static_cast<int>(std::ceil(b.y_max_px / cell_px)) - 1, 0, frame.height - 1);
    int cells = 0;
    int found_column_min = column_max + 1;
    int found_column_max = column_min - 1;
    int found_row_min = row_max + 1;
    int found_row_max = row_min - 1;
    for (int row = row_min; row <= row_max; ++row)
      for (int column = column_min; column <= column_max; ++column)
        if (frame.at(kRotorChannel, row, column) >= min_rotor_value) {
          ++cells;
          found_column_min = std::min(found_column_min, column);
          found_column_max = std::max(found_column_max, column);
          found_row_min = std::min(found_row_min, row);
          found_row_max = std::max(found_row_max, row);
        }
    // A drone's rotors span most of its box; a small drone's inside a box many times its size
    // is no evidence for that box.
    const double width_cells = (b.x_max_px - b.x_min_px) / cell_px;
    const double height_cells = (b.y_max_px - b.y_min_px) / cell_px;
    if (found_column_max - found_column_min + 1 < kRotorSpan * width_cells - 1.0 ||
        found_row_max - found_row_min + 1 < kRotorSpan * height_cells - 1.0)
      return 0;
    rotor_extent = {std::max(b.x_min_px, found_column_min * cell_px - margin_px),
                    std::max(b.y_min_px, found_row_min * cell_px - margin_px),
                    std::min(b.x_max_px, (found_column_max + 1) * cell_px + margin_px),
                    std::min(b.y_max_px, (found_row_max + 1) * cell_px + margin_px)};
    return cells;
  };
  for (const ScoredBox& box : boxes_) {
    rotor_extent = {};
    if (config_.min_rotor_cells > 0 && rotor_cells(box.box) < config_.min_rotor_cells) continue;
    Detection d;
    d.t_us = frame.t_end_us;
    d.x_min_px = box.box.x_min_px;
    d.y_min_px = box.box.y_min_px;
    d.x_max_px = box.box.x_max_px;
    d.y_max_px = box.box.y_max_px;
    d.score = box.score;
    if (config_.rotor_fit_max_px > 0.0 && config_.min_rotor_cells > 0)
      fit_to_rotors(d, rotor_extent);
    detections_.push_back(d);
  }
  drop_repeated_boxes(detections_, config_.max_overlap_iou, config_.max_inside_share);
  if (config_.rotor_box_min_score < 1.0) add_rotor_boxes(frame, min_rotor_value);
  hidden_.update(frame.t_end_us, detections_);
  std::stable_sort(detections_.begin(), detections_.end(),
                   [](const Detection& a, const Detection& b) { return a.score > b.score; });
}

void CnnDetector::fit_to_rotors(Detection& d, const ImageBox& rotors) const {
  const double width_px = d.x_max_px - d.x_min_px;
  const double height_px = d.y_max_px - d.y_min_px;
  const double rotors_width_px = rotors.x_max_px - rotors.x_min_px;
  const double rotors_height_px = rotors.y_max_px - rotors.y_min_px;
  if (rotors.area_px2() <= 0.0 || std::max(width_px, height_px) > config_.rotor_fit_max_px ||
      std::max(rotors_width_px, rotors_height_px) >
          kRotorFitMaxAspect * std::min(rotors_width_px, rotors_height_px) ||
      rotors.area_px2() >= kRotorFitMaxShare * width_px * height_px)
    return;
  d.x_min_px = rotors.x_min_px;
  d.y_min_px = rotors.y_min_px;
  d.x_max_px = rotors.x_max_px;
  d.y_max_px = rotors.y_max_px;
}

void CnnDetector::add_rotor_boxes(const CnnFrame& frame, double min_rotor_value) {
  const int width = frame.width;
  const int height = frame.height;
  const double cell_px = static_cast<double>(config_.sensor.width) / static_cast<double>(width);
  const int reach = 1 + static_cast<int>(config_.rotor_merge_gap_px / cell_px);
  // Boxes and scores as the rotor detector draws them.
  const RotorDetectorConfig rotor{};
  rotor_labels_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), -1);
  const auto is_rotor = [&](int row, int column) {
    return frame.at(kRotorChannel, row, column) >= min_rotor_value;
  };
  const std::size_t network_boxes = detections_.size();
  std::int32_t cluster = 0;
  for (int seed = 0; seed < width * height; ++seed) {
    if (rotor_labels_[static_cast<std::size_t>(seed)] >= 0 || !is_rotor(seed / width, seed % width))
      continue;
    rotor_labels_[static_cast<std::size_t>(seed)] = cluster;
    rotor_stack_.assign(1, seed);
    int column_min = width, column_max = -1, row_min = height, row_max = -1, cells = 0;
    double votes = 0.0;
    while (!rotor_stack_.empty()) {
      const int cell = rotor_stack_.back();
      rotor_stack_.pop_back();
      const int row = cell / width;
      const int column = cell % width;
      ++cells;
      votes += cnn_channel_count(frame.at(kRotorChannel, row, column));
      column_min = std::min(column_min, column);
      column_max = std::max(column_max, column);
      row_min = std::min(row_min, row);
      row_max = std::max(row_max, row);
      for (int r = std::max(0, row - reach); r <= std::min(height - 1, row + reach); ++r)
        for (int c = std::max(0, column - reach); c <= std::min(width - 1, column + reach); ++c) {
          const auto other = static_cast<std::size_t>(r * width + c);
          if (rotor_labels_[other] < 0 && is_rotor(r, c)) {
            rotor_labels_[other] = cluster;
            rotor_stack_.push_back(r * width + c);
          }
        }
    }
    ++cluster;
    const double score = 1.0 - std::exp(-votes / rotor.score_votes);
    if (cells < kMinRotorBoxCells || score < config_.rotor_box_min_score) continue;
    // A drone's rotors make an about square cluster; one cut by the image's edge, or a long one
    // (part of a drone, two drones), is left to the network.
    const int cluster_width = column_max - column_min + 1;
    const int cluster_height = row_max - row_min + 1;
    if (column_min == 0 || row_min == 0 || column_max == width - 1 || row_max == height - 1 ||
        std::max(cluster_width, cluster_height) >
            kRotorBoxMaxAspect * std::min(cluster_width, cluster_height))
      continue;
    Detection d;
    d.t_us = frame.t_end_us;
    d.x_min_px = std::max(0.0, column_min * cell_px - rotor.margin_px);
    d.y_min_px = std::max(0.0, row_min * cell_px - rotor.margin_px);
    d.x_max_px =
        std::min<double>(config_.sensor.width, (column_max + 1) * cell_px + rotor.margin_px);
    d.y_max_px = std::min<double>(config_.sensor.height, (row_max + 1) * cell_px + rotor.margin_px);
    d.score = score;
    d.votes = static_cast<std::uint32_t>(votes);
    const ImageBox box = image_box(d);
    const bool touched = std::any_of(
        detections_.begin(), detections_.begin() + static_cast<std::ptrdiff_t>(network_boxes),
        [&](const Detection& other) { return intersection_area_px2(box, image_box(other)) > 0.0; });
    if (!touched) detections_.push_back(d);
  }
}

void drop_repeated_boxes(std::vector<Detection>& boxes, double max_overlap_iou,
                         double max_inside_share) {
  std::stable_sort(boxes.begin(), boxes.end(),
                   [](const Detection& a, const Detection& b) { return a.score > b.score; });
  const auto share_inside = [](const ImageBox& part, const ImageBox& whole) {
    const double area = part.area_px2();
    return area > 0.0 ? intersection_area_px2(part, whole) / area : 0.0;
  };
  std::size_t kept = 0;
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const ImageBox box = image_box(boxes[i]);
    const auto kept_end = boxes.begin() + static_cast<std::ptrdiff_t>(kept);
    const bool repeats = std::any_of(boxes.begin(), kept_end, [&](const Detection& before) {
      const ImageBox other = image_box(before);
      const double overlap = intersection_over_union(box, other);
      if (overlap > max_overlap_iou) return true;
      if (max_inside_share >= 1.0) return false;
      // A second peak of one drone's heat, nearly all inside the first's box.
      if (overlap > kNestedMinIou && share_inside(box, other) > kNestedShare) return true;
      if (other.area_px2() < kWholeOverPartArea * box.area_px2() ||
          share_inside(box, other) <= max_inside_share)
        return false;
      // A box over another kept drone's is two drones blended (one over the other), not one
      // drone whole: a box inside it may be the right one. A drone's box is a large share of
      // their blend's; the boxes of a near drone's parts are small shares of its whole.
      return std::none_of(boxes.begin(), kept_end, [&](const Detection& third) {
        const ImageBox drone = image_box(third);
        return &third != &before && drone.area_px2() >= kBlendedMinArea * other.area_px2() &&
               share_inside(drone, other) > kBlendedShare;
      });
    });
    if (!repeats) boxes[kept++] = boxes[i];
  }
  boxes.resize(kept);
}

CnnTrainingReport train_cnn_detector(
    const CnnDataset& train, const CnnDataset& validation, const CnnTrainingConfig& config,
    const std::filesystem::path& model_path,
    const std::function<void(const CnnTrainingProgress&)>& on_progress,
    const std::function<void(const CnnEpochReport&)>& on_epoch) {
  return plugin::api().train(train, validation, config, model_path, on_progress, on_epoch);
}

}  // namespace evmocap::detect
