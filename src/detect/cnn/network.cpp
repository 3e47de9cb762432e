#include "network.hpp"

#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_input.hpp>
#include <fstream>
#include <iterator>
#include <sstream>
#include <utility>

namespace evmocap::detect::cnn {
namespace F = torch::nn::functional;

ConvBnImpl::ConvBnImpl(int in, int out, int stride) {
  conv = register_module(
      "conv", torch::nn::Conv2d(
                  torch::nn::Conv2dOptions(in, out, 3).stride(stride).padding(1).bias(false)));
  norm = register_module("norm", torch::nn::BatchNorm2d(out));
}

torch::Tensor ConvBnImpl::forward(const torch::Tensor& x) {
  return torch::relu(norm(conv(x)));
}

namespace {

torch::nn::Conv2d projection(int in, int out) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1));
}

torch::Tensor upsample_to(const torch::Tensor& x, const torch::Tensor& like) {
  return F::interpolate(x, F::InterpolateFuncOptions()
                               .size(std::vector<std::int64_t>{like.size(2), like.size(3)})
                               .mode(torch::kNearest));
}

}  // namespace

CentreNetLiteImpl::CentreNetLiteImpl(int input_channels, int width) {
  const int w1 = width;
  const int w2 = 2 * width;
  const int w3 = 4 * width;
  const int w4 = 16 * width / 3;
  const int top = std::max(8, 4 * width / 3);
  stem = register_module("stem", ConvBn(input_channels, w1, 2));
  down2 = register_module("down2", ConvBn(w1, w2, 2));
  body2 = register_module("body2", ConvBn(w2, w2, 1));
  down3 = register_module("down3", ConvBn(w2, w3, 2));
  body3 = register_module("body3", ConvBn(w3, w3, 1));
  down4 = register_module("down4", ConvBn(w3, w4, 2));
  body4 = register_module("body4", ConvBn(w4, w4, 1));
  lateral1 = register_module("lateral1", projection(w1, top));
  lateral2 = register_module("lateral2", projection(w2, top));
  lateral3 = register_module("lateral3", projection(w3, top));
  lateral4 = register_module("lateral4", projection(w4, top));
  head = register_module("head", ConvBn(top, top, 1));
  out = register_module("out", projection(top, kOutputs));
  // A low prior for a centre (CenterNet's -2.19: p = 0.1) keeps the first steps stable.
  torch::NoGradGuard no_grad;
  out->bias.zero_();
  out->bias[0].fill_(-2.19);
}

torch::Tensor CentreNetLiteImpl::forward(torch::Tensor x) {
  const std::int64_t height = x.size(2);
  const std::int64_t width = x.size(3);
  const std::int64_t padded_height = (height + 15) / 16 * 16;
  const std::int64_t padded_width = (width + 15) / 16 * 16;
  if (padded_height != height || padded_width != width)
    x = F::pad(x, F::PadFuncOptions({0, padded_width - width, 0, padded_height - height}));
  const torch::Tensor c1 = stem(x);
  const torch::Tensor c2 = body2(down2(c1));
  const torch::Tensor c3 = body3(down3(c2));
  const torch::Tensor c4 = body4(down4(c3));
  torch::Tensor p = lateral4(c4);
  p = lateral3(c3) + upsample_to(p, c3);
  p = lateral2(c2) + upsample_to(p, c2);
  p = lateral1(c1) + upsample_to(p, c1);
  const torch::Tensor y = out(head(torch::relu(p)));
  return y.slice(2, 0, (height + 1) / 2).slice(3, 0, (width + 1) / 2);
}

std::vector<std::vector<ScoredBox>> decode(const torch::Tensor& output,
                                           const CnnModelHeader& header, double min_score,
                                           std::size_t max_boxes) {
  const torch::Tensor heat = torch::sigmoid(output.narrow(1, 0, 1)).contiguous();
  const torch::Tensor peaks =
      F::max_pool2d(heat, F::MaxPool2dFuncOptions(3).stride(1).padding(1)).contiguous();
  const torch::Tensor values = output.contiguous();
  const auto heat_at = heat.accessor<float, 4>();
  const auto peak_at = peaks.accessor<float, 4>();
  const auto value_at = values.accessor<float, 4>();
  const double cell = cell_px(header);
  const double sensor_width = header.sensor.width;
  const double sensor_height = header.sensor.height;
  std::vector<std::vector<ScoredBox>> boxes(static_cast<std::size_t>(output.size(0)));
  for (std::int64_t n = 0; n < output.size(0); ++n) {
    std::vector<ScoredBox>& found = boxes[static_cast<std::size_t>(n)];
    for (std::int64_t row = 0; row < output.size(2); ++row) {
      for (std::int64_t column = 0; column < output.size(3); ++column) {
        const float score = heat_at[n][0][row][column];
        if (score < min_score || score < peak_at[n][0][row][column]) continue;
        const double centre_x =
            (static_cast<double>(column) + 0.5 + value_at[n][3][row][column]) * cell;
        const double centre_y =
            (static_cast<double>(row) + 0.5 + value_at[n][4][row][column]) * cell;
        const double box_width =
            std::exp(std::clamp(static_cast<double>(value_at[n][1][row][column]), -5.0, 5.0)) *
            header.size_scale_px;
        const double box_height =
            std::exp(std::clamp(static_cast<double>(value_at[n][2][row][column]), -5.0, 5.0)) *
            header.size_scale_px;
        ScoredBox box;
        box.score = score;
        box.box = {std::clamp(centre_x - 0.5 * box_width, 0.0, sensor_width),
                   std::clamp(centre_y - 0.5 * box_height, 0.0, sensor_height),
                   std::clamp(centre_x + 0.5 * box_width, 0.0, sensor_width),
                   std::clamp(centre_y + 0.5 * box_height, 0.0, sensor_height)};
        if (box.box.area_px2() > 0.0) found.push_back(box);
      }
    }
    std::sort(found.begin(), found.end(),
              [](const ScoredBox& a, const ScoredBox& b) { return a.score > b.score; });
    if (found.size() > max_boxes) found.resize(max_boxes);
  }
  return boxes;
}

Targets make_targets(const std::vector<std::vector<ImageBox>>& boxes,
                     const std::vector<std::vector<ImageBox>>& ignored,
                     const CnnModelHeader& header, std::int64_t output_height,
                     std::int64_t output_width) {
  const auto batch = static_cast<std::int64_t>(boxes.size());
  Targets targets;
  targets.heat = torch::zeros({batch, 1, output_height, output_width});
  targets.heat_weight = torch::ones({batch, 1, output_height, output_width});
  targets.mask = torch::zeros({batch, 1, output_height, output_width});
  targets.regression = torch::zeros({batch, 4, output_height, output_width});
  auto heat = targets.heat.accessor<float, 4>();
  auto weight = targets.heat_weight.accessor<float, 4>();
  auto mask = targets.mask.accessor<float, 4>();
  auto regression = targets.regression.accessor<float, 4>();
  const double cell = cell_px(header);
  const auto cell_of = [&](double px, std::int64_t cells) {
    return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(px / cell)), 0, cells - 1);
  };
  for (std::int64_t n = 0; n < batch; ++n) {
    for (const ImageBox& box : ignored[static_cast<std::size_t>(n)]) {
      for (std::int64_t row = cell_of(box.y_min_px, output_height);
           row <= cell_of(box.y_max_px, output_height); ++row)
        for (std::int64_t column = cell_of(box.x_min_px, output_width);
             column <= cell_of(box.x_max_px, output_width); ++column)
          weight[n][0][row][column] = 0.0f;
    }
    for (const ImageBox& box : boxes[static_cast<std::size_t>(n)]) {
      const double box_width = box.x_max_px - box.x_min_px;
      const double box_height = box.y_max_px - box.y_min_px;
      if (box_width < 1.0 || box_height < 1.0) continue;
      const double centre_x = 0.5 * (box.x_min_px + box.x_max_px) / cell;
      const double centre_y = 0.5 * (box.y_min_px + box.y_max_px) / cell;
      const auto column = static_cast<std::int64_t>(std::floor(centre_x));
      const auto row = static_cast<std::int64_t>(std::floor(centre_y));
      if (column < 0 || row < 0 || column >= output_width || row >= output_height) continue;
      const double sigma = std::max(0.5, (box_width + box_height) / (12.0 * cell));
      const auto reach = static_cast<std::int64_t>(std::ceil(3.0 * sigma));
      for (std::int64_t r = std::max<std::int64_t>(0, row - reach);
           r <= std::min(output_height - 1, row + reach); ++r) {
        for (std::int64_t c = std::max<std::int64_t>(0, column - reach);
             c <= std::min(output_width - 1, column + reach); ++c) {
          const double d2 =
              static_cast<double>((r - row) * (r - row) + (c - column) * (c - column));
          const auto value = static_cast<float>(std::exp(-d2 / (2.0 * sigma * sigma)));
          heat[n][0][r][c] = std::max(heat[n][0][r][c], value);
          weight[n][0][r][c] = 1.0f;
        }
      }
      heat[n][0][row][column] = 1.0f;
      mask[n][0][row][column] = 1.0f;
      regression[n][0][row][column] =
          static_cast<float>(std::log(box_width / header.size_scale_px));
      regression[n][1][row][column] =
          static_cast<float>(std::log(box_height / header.size_scale_px));
      regression[n][2][row][column] =
          static_cast<float>(centre_x - static_cast<double>(column) - 0.5);
      regression[n][3][row][column] = static_cast<float>(centre_y - static_cast<double>(row) - 0.5);
    }
  }
  return targets;
}

std::array<torch::Tensor, 3> loss(const torch::Tensor& output, const Targets& targets) {
  const torch::Tensor logits = output.narrow(1, 0, 1);
  const torch::Tensor p = torch::sigmoid(logits).clamp(1e-4, 1.0 - 1e-4);
  const torch::Tensor positive = targets.heat.eq(1.0f).to(torch::kFloat);
  const torch::Tensor objects = positive.sum().clamp_min(1.0);
  const torch::Tensor positive_loss = torch::log(p) * torch::pow(1.0 - p, 2) * positive;
  const torch::Tensor negative_loss = torch::log(1.0 - p) * torch::pow(p, 2) *
                                      torch::pow(1.0 - targets.heat, 4) * (1.0 - positive) *
                                      targets.heat_weight;
  const torch::Tensor heat_loss = -(positive_loss.sum() + negative_loss.sum()) / objects;
  const torch::Tensor box_loss =
      (torch::abs(output.narrow(1, 1, 4) - targets.regression) * targets.mask).sum() / objects;
  return {heat_loss + box_loss, heat_loss, box_loss};
}

std::pair<CnnModelHeader, CentreNetLite> load_model(const std::filesystem::path& path) {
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
  CentreNetLite network(header.input_channels, header.width);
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
  return {std::move(header), std::move(network)};
}

}  // namespace evmocap::detect::cnn
