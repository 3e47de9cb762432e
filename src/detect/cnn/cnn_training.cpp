#include <algorithm>
#include <chrono>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_model_file.hpp>
#include <evmocap/detect/cnn_training.hpp>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <sstream>

#include "network.hpp"

namespace evmocap::detect {
namespace {

struct Batch {
  torch::Tensor input;
  std::vector<std::vector<ImageBox>> boxes;
  std::vector<std::vector<ImageBox>> ignored;
};

torch::Tensor sample_tensor(const CnnDataset& data, const CnnSample& sample) {
  return torch::from_blob(const_cast<std::uint8_t*>(sample.input.data()),
                          {kCnnInputChannels, data.height, data.width}, torch::kUInt8)
      .to(torch::kFloat)
      .div_(kCnnInputQuantum);
}

/// A box moved by (dx, dy) pixels and mirrored as asked, then clipped to the sensor; it is
/// `kept` when at least half of it is still on the sensor.
ImageBox moved(const ImageBox& box, const CnnDataset& data, bool flip_x, bool flip_y, double dx_px,
               double dy_px, bool& kept) {
  const double width = data.sensor.width;
  const double height = data.sensor.height;
  // Frames are whole cells: a mirror turns about the frame's edge, not the sensor's.
  const double frame_width = static_cast<double>(data.width * data.downscale);
  const double frame_height = static_cast<double>(data.height * data.downscale);
  ImageBox b = box;
  if (flip_x) b = {frame_width - box.x_max_px, b.y_min_px, frame_width - box.x_min_px, b.y_max_px};
  if (flip_y)
    b = {b.x_min_px, frame_height - box.y_max_px, b.x_max_px, frame_height - box.y_min_px};
  b = {b.x_min_px + dx_px, b.y_min_px + dy_px, b.x_max_px + dx_px, b.y_max_px + dy_px};
  const double area = b.area_px2();
  const ImageBox clipped{std::clamp(b.x_min_px, 0.0, width), std::clamp(b.y_min_px, 0.0, height),
                         std::clamp(b.x_max_px, 0.0, width), std::clamp(b.y_max_px, 0.0, height)};
  kept = area > 0.0 && clipped.area_px2() >= 0.5 * area;
  return clipped;
}

/// Adds 1-3 things that are not drones: a band (a shadow's or a door's moving edge, a cable) or
/// a ring (a person's or a ball's outline) of ON and OFF events and polarity changes, but no
/// repeated blade-pass periods; the simulator's scenes have none.
void add_distractors(torch::Tensor& x, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto cells = x.accessor<float, 3>();
  const auto height = static_cast<double>(x.size(1));
  const auto width = static_cast<double>(x.size(2));
  const int count = 1 + static_cast<int>(unit(rng) * 3.0);
  for (int k = 0; k < count; ++k) {
    const double centre_x = unit(rng) * width;
    const double centre_y = unit(rng) * height;
    const bool band = unit(rng) < 0.6;
    const double angle = unit(rng) * std::numbers::pi;
    const double half_thickness = 0.5 + unit(rng) * 1.5;
    const double half_length = 5.0 + unit(rng) * width;
    const double radius = 3.0 + unit(rng) * 12.0;
    const double on = unit(rng) < 0.7 ? 0.2 + 0.7 * unit(rng) : 0.0;
    const double off = unit(rng) < 0.7 ? 0.2 + 0.7 * unit(rng) : 0.0;
    const double changes = 0.8 * unit(rng) * std::max(on, off);
    const double reach = band ? half_length : radius + half_thickness;
    for (int row = std::max(0, static_cast<int>(centre_y - reach));
         row < std::min(static_cast<int>(height), static_cast<int>(centre_y + reach) + 1); ++row) {
      for (int column = std::max(0, static_cast<int>(centre_x - reach));
           column < std::min(static_cast<int>(width), static_cast<int>(centre_x + reach) + 1);
           ++column) {
        const double dx = column + 0.5 - centre_x;
        const double dy = row + 0.5 - centre_y;
        const bool inside =
            band ? std::abs(-dx * std::sin(angle) + dy * std::cos(angle)) < half_thickness &&
                       std::abs(dx * std::cos(angle) + dy * std::sin(angle)) < half_length
                 : std::abs(std::hypot(dx, dy) - radius) < half_thickness;
        if (!inside) continue;
        const double jitter = 0.7 + 0.3 * unit(rng);
        cells[0][row][column] = std::max(cells[0][row][column], static_cast<float>(on * jitter));
        cells[1][row][column] = std::max(cells[1][row][column], static_cast<float>(off * jitter));
        cells[2][row][column] =
            std::max(cells[2][row][column], static_cast<float>(changes * jitter));
      }
    }
  }
}

/// Random mirrors, a shift of up to an eighth of the frame, a gain, sparse noise and things that
/// are not drones: drones anywhere, in any direction, at other event rates, over noisier sensors
/// and among moving edges.
Batch make_batch(const CnnDataset& data, std::span<const std::size_t> indices, std::mt19937_64& rng,
                 bool augment) {
  Batch batch;
  std::vector<torch::Tensor> inputs;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const std::size_t index : indices) {
    const CnnSample& sample = data.samples[index];
    torch::Tensor x = sample_tensor(data, sample);
    std::vector<ImageBox> boxes;
    std::vector<ImageBox> ignored;
    if (!augment) {
      boxes = sample.boxes;
      ignored = sample.ignored;
    } else {
      const bool flip_x = unit(rng) < 0.5;
      const bool flip_y = unit(rng) < 0.5;
      const int reach_x = data.width / 8;
      const int reach_y = data.height / 8;
      const int shift_x = std::uniform_int_distribution<int>(-reach_x, reach_x)(rng);
      const int shift_y = std::uniform_int_distribution<int>(-reach_y, reach_y)(rng);
      if (flip_x) x = torch::flip(x, {2});
      if (flip_y) x = torch::flip(x, {1});
      if (shift_x != 0 || shift_y != 0) {
        x = torch::roll(x, {shift_y, shift_x}, {1, 2});
        if (shift_y > 0) x.narrow(1, 0, shift_y).zero_();
        if (shift_y < 0) x.narrow(1, data.height + shift_y, -shift_y).zero_();
        if (shift_x > 0) x.narrow(2, 0, shift_x).zero_();
        if (shift_x < 0) x.narrow(2, data.width + shift_x, -shift_x).zero_();
      }
      const double dx_px = shift_x * data.downscale;
      const double dy_px = shift_y * data.downscale;
      bool kept = false;
      for (const ImageBox& box : sample.ignored)
        ignored.push_back(moved(box, data, flip_x, flip_y, dx_px, dy_px, kept));
      for (const ImageBox& box : sample.boxes) {
        const ImageBox b = moved(box, data, flip_x, flip_y, dx_px, dy_px, kept);
        (kept ? boxes : ignored).push_back(b);
      }
      x.mul_(static_cast<float>(0.75 + 0.5 * unit(rng)));
      if (unit(rng) < 0.5) {
        const double fraction = 0.01 * unit(rng);
        const torch::Tensor speckle =
            (torch::rand({kCnnInputChannels, data.height, data.width}) < fraction)
                .to(torch::kFloat) *
            torch::rand({kCnnInputChannels, data.height, data.width}) * 0.5;
        x.add_(speckle);
      }
      if (unit(rng) < 0.5) add_distractors(x, rng);
    }
    inputs.push_back(x);
    batch.boxes.push_back(std::move(boxes));
    batch.ignored.push_back(std::move(ignored));
  }
  batch.input = torch::stack(inputs);
  return batch;
}

struct Scores {
  double precision{0.0};
  double recall{0.0};
  double f1{0.0};
};

/// Precision and recall at IoU 0.5: per frame, detections highest score first, each to the
/// unmatched true box it overlaps most; one overlapping an ignored box counts neither way.
Scores score(cnn::CentreNetLite& network, const CnnDataset& data, const CnnModelHeader& header,
             double min_score) {
  torch::NoGradGuard no_grad;
  network->eval();
  std::mt19937_64 unused(0);
  std::size_t true_positives = 0;
  std::size_t false_positives = 0;
  std::size_t truths = 0;
  std::vector<std::size_t> indices;
  constexpr std::size_t kBatch = 32;
  for (std::size_t first = 0; first < data.samples.size(); first += kBatch) {
    indices.clear();
    for (std::size_t i = first; i < std::min(first + kBatch, data.samples.size()); ++i)
      indices.push_back(i);
    const Batch batch = make_batch(data, indices, unused, false);
    const auto found = cnn::decode(network->forward(batch.input), header, min_score);
    for (std::size_t n = 0; n < found.size(); ++n) {
      const std::vector<ImageBox>& boxes = batch.boxes[n];
      truths += boxes.size();
      std::vector<bool> matched(boxes.size(), false);
      for (const ScoredBox& detection : found[n]) {
        double best_iou = 0.5;
        std::size_t best = boxes.size();
        for (std::size_t t = 0; t < boxes.size(); ++t) {
          const double iou = intersection_over_union(detection.box, boxes[t]);
          if (!matched[t] && iou >= best_iou) {
            best_iou = iou;
            best = t;
          }
        }
        if (best < boxes.size()) {
          matched[best] = true;
          ++true_positives;
          continue;
        }
        const bool on_ignored = std::any_of(
            batch.ignored[n].begin(), batch.ignored[n].end(),
            [&](const ImageBox& b) { return intersection_over_union(detection.box, b) >= 0.5; });
        if (!on_ignored) ++false_positives;
      }
    }
  }
  network->train();
  Scores s;
  const auto found = static_cast<double>(true_positives + false_positives);
  s.precision = found > 0 ? static_cast<double>(true_positives) / found : 0.0;
  s.recall = truths > 0 ? static_cast<double>(true_positives) / static_cast<double>(truths) : 0.0;
  s.f1 = s.precision + s.recall > 0 ? 2.0 * s.precision * s.recall / (s.precision + s.recall) : 0.0;
  return s;
}

void save_model(cnn::CentreNetLite& network, const CnnModelHeader& header,
                const std::filesystem::path& path) {
  torch::serialize::OutputArchive archive;
  network->save(archive);
  std::ostringstream weights;
  archive.save_to(weights);
  const std::filesystem::path partial = path.string() + ".partial";
  {
    std::ofstream file(partial, std::ios::binary | std::ios::trunc);
    if (!file) throw IoError("cannot write the model", partial.string());
    const std::string head = serialise_cnn_model_header(header);
    file.write(head.data(), static_cast<std::streamsize>(head.size()));
    const std::string body = weights.str();
    file.write(body.data(), static_cast<std::streamsize>(body.size()));
    if (!file) throw IoError("cannot write the model", partial.string());
  }
  std::error_code error;
  std::filesystem::rename(partial, path, error);
  if (error) throw IoError("cannot write the model: " + error.message(), path.string());
}

void check(const CnnDataset& data, const char* key) {
  if (data.samples.empty()) throw ConfigError(key, "has no frames");
  if (data.width <= 0 || data.height <= 0) throw ConfigError(key, "has frames without a size");
  const auto size = static_cast<std::size_t>(kCnnInputChannels) *
                    static_cast<std::size_t>(data.width) * static_cast<std::size_t>(data.height);
  for (const CnnSample& sample : data.samples)
    if (sample.input.size() != size) throw ConfigError(key, "has a frame of another size");
}

}  // namespace

namespace cnn {

CnnTrainingReport train(const CnnDataset& train, const CnnDataset& validation,
                        const CnnTrainingConfig& config, const std::filesystem::path& model_path,
                        const std::function<void(const CnnTrainingProgress&)>& on_progress,
                        const std::function<void(const CnnEpochReport&)>& on_epoch) {
  check(train, "training data");
  check(validation, "validation data");
  if (validation.sensor != train.sensor || validation.downscale != train.downscale ||
      validation.width != train.width || validation.height != train.height)
    throw ConfigError("validation data",
                      "has another sensor size or downscale than the training data");
  if (config.epochs < 1) throw ConfigError("epochs", "must be at least 1");
  if (config.batch < 1 || config.batch > 4096) throw ConfigError("batch", "must lie in [1, 4096]");
  if (!(config.learning_rate > 0.0)) throw ConfigError("learning_rate", "must be positive");
  if (config.patience < 1) throw ConfigError("patience", "must be at least 1");
  if (config.threads < 1 || config.threads > 256)
    throw ConfigError("threads", "must lie in [1, 256]");
  if (config.width < 4 || config.width > 256) throw ConfigError("width", "must lie in [4, 256]");

  const auto start = std::chrono::steady_clock::now();
  torch::manual_seed(config.seed);
  torch::set_num_threads(config.threads);
  std::mt19937_64 rng(config.seed);

  CnnModelHeader header;
  header.sensor = train.sensor;
  header.downscale = train.downscale;
  header.window_us = train.window_us;
  header.input_channels = kCnnInputChannels;
  header.width = config.width;
  header.training_json = config.training_json;
  cnn::CentreNetLite network(kCnnInputChannels, config.width);
  if (!config.init_model.empty()) {
    auto [init_header, init_network] = cnn::load_model(config.init_model);
    const std::string init = "init model '" + config.init_model.string() + "'";
    if (init_header.sensor != train.sensor || init_header.downscale != train.downscale ||
        init_header.window_us != train.window_us)
      throw ConfigError(init, "was made for " + std::to_string(init_header.sensor.width) + " x " +
                                  std::to_string(init_header.sensor.height) + " pixels, cells of " +
                                  std::to_string(init_header.downscale) + ", windows of " +
                                  std::to_string(init_header.window_us) +
                                  " us: not the training data's frames");
    header.width = init_header.width;
    header.size_scale_px = init_header.size_scale_px;
    network = std::move(init_network);
  }
  network->train();
  torch::optim::AdamW optimiser(
      network->parameters(),
      torch::optim::AdamWOptions(config.learning_rate).weight_decay(config.weight_decay));

  CnnTrainingReport report;
  for (const torch::Tensor& p : network->parameters()) report.parameters += p.numel();
  const auto samples = static_cast<std::int64_t>(train.samples.size());
  const std::int64_t steps_per_epoch = (samples + config.batch - 1) / config.batch;
  std::int64_t total_steps = steps_per_epoch * config.epochs;
  if (config.max_steps >= 0) total_steps = std::min(total_steps, config.max_steps);
  const std::int64_t warm_up = std::min<std::int64_t>(200, total_steps / 10 + 1);
  std::vector<std::size_t> order(train.samples.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;

  double best_f1 = -1.0;
  int since_best = 0;
  for (int epoch = 1; epoch <= config.epochs && report.steps < total_steps; ++epoch) {
    const auto epoch_start = std::chrono::steady_clock::now();
    std::shuffle(order.begin(), order.end(), rng);
    double loss_sum = 0.0;
    std::int64_t step = 0;
    for (; step < steps_per_epoch && report.steps < total_steps; ++step, ++report.steps) {
      const double t = static_cast<double>(report.steps);
      const double rate =
          report.steps < warm_up
              ? config.learning_rate * (t + 1.0) / static_cast<double>(warm_up)
              : config.learning_rate * 0.5 *
                    (1.0 + std::cos(std::numbers::pi * (t - static_cast<double>(warm_up)) /
                                    static_cast<double>(
                                        std::max<std::int64_t>(1, total_steps - warm_up))));
      for (auto& group : optimiser.param_groups())
        static_cast<torch::optim::AdamWOptions&>(group.options()).lr(rate);
      const auto first = static_cast<std::size_t>(step * config.batch);
      const std::size_t last =
          std::min(order.size(), first + static_cast<std::size_t>(config.batch));
      const Batch batch = make_batch(
          train, std::span<const std::size_t>(order).subspan(first, last - first), rng, true);
      const torch::Tensor output = network->forward(batch.input);
      const cnn::Targets targets =
          cnn::make_targets(batch.boxes, batch.ignored, header, output.size(2), output.size(3));
      const auto losses = cnn::loss(output, targets);
      optimiser.zero_grad();
      losses[0].backward();
      optimiser.step();
      loss_sum += losses[0].item<double>();
      if (on_progress)
        on_progress({epoch, config.epochs, step + 1, steps_per_epoch,
                     loss_sum / static_cast<double>(step + 1)});
    }
    const Scores scores = score(network, validation, header, config.min_score);
    CnnEpochReport epoch_report;
    epoch_report.epoch = epoch;
    epoch_report.loss = step > 0 ? loss_sum / static_cast<double>(step) : 0.0;
    epoch_report.precision = scores.precision;
    epoch_report.recall = scores.recall;
    epoch_report.f1 = scores.f1;
    epoch_report.best = scores.f1 > best_f1;
    epoch_report.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - epoch_start).count();
    if (epoch_report.best) {
      best_f1 = scores.f1;
      report.best_epoch = epoch;
      since_best = 0;
      nlohmann::ordered_json training = nlohmann::ordered_json::parse(config.training_json);
      training["epoch"] = epoch;
      training["steps"] = report.steps;
      training["parameters"] = report.parameters;
      training["validation_precision"] = scores.precision;
      training["validation_recall"] = scores.recall;
      header.training_json = training.dump();
      save_model(network, header, model_path);
    } else {
      ++since_best;
    }
    report.epochs.push_back(epoch_report);
    if (on_epoch) on_epoch(epoch_report);
    if (since_best >= config.patience) {
      report.stopped_early = true;
      break;
    }
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace cnn
}  // namespace evmocap::detect
