#pragma once

// The CNN detector's network, its decoding and its loss (internal to detect_cnn).
//
// A small single-stage, anchor-free detector in the manner of CenterNet: four stride-2 stages
// (width w, 2w, 4w, 16w/3 channels), a top-down path that adds each stage's 1 x 1 projection to
// the one below, upsampled, and a head at half the input's resolution. Per output cell the head
// gives a centre heat-map logit, the box's log width and height (over size_scale_px), and the
// centre's offset within the cell. For 4 input channels and w = 24: about 430,000 parameters.

#include <torch/torch.h>

#include <cstdint>
#include <evmocap/core/image_box.hpp>
#include <evmocap/detect/cnn_model_file.hpp>
#include <filesystem>
#include <utility>
#include <vector>

namespace evmocap::detect::cnn {

inline constexpr int kOutputs = 5;  // heat, log w, log h, dx, dy

struct ConvBnImpl : torch::nn::Module {
  ConvBnImpl(int in, int out, int stride);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d norm{nullptr};
};
TORCH_MODULE(ConvBn);

struct CentreNetLiteImpl : torch::nn::Module {
  CentreNetLiteImpl(int input_channels, int width);
  /// @param x N x C x H x W (any H, W: padded inside to a multiple of 16)
  /// @return N x kOutputs x ceil(H / 2) x ceil(W / 2)
  torch::Tensor forward(torch::Tensor x);

  ConvBn stem{nullptr}, down2{nullptr}, body2{nullptr}, down3{nullptr}, body3{nullptr},
      down4{nullptr}, body4{nullptr};
  torch::nn::Conv2d lateral1{nullptr}, lateral2{nullptr}, lateral3{nullptr}, lateral4{nullptr};
  ConvBn head{nullptr};
  torch::nn::Conv2d out{nullptr};
};
TORCH_MODULE(CentreNetLite);

/// Output cells are this many sensor pixels wide.
[[nodiscard]] inline double cell_px(const CnnModelHeader& header) {
  return 2.0 * header.downscale;
}

/// Per image of a batch, the boxes of the output's peaks scoring at least `min_score`
/// (a peak: the highest in its 3 x 3 cells), in sensor pixels, clipped to the sensor.
[[nodiscard]] std::vector<std::vector<ScoredBox>> decode(const torch::Tensor& output,
                                                         const CnnModelHeader& header,
                                                         double min_score,
                                                         std::size_t max_boxes = 64);

/// Training targets of a batch: heat N x 1 x H x W (Gaussian peaks), heat_weight (0 inside
/// boxes to ignore), and per centre cell its box's regression targets (mask N x 1 x H x W,
/// regression N x 4 x H x W).
struct Targets {
  torch::Tensor heat;
  torch::Tensor heat_weight;
  torch::Tensor mask;
  torch::Tensor regression;
};
[[nodiscard]] Targets make_targets(const std::vector<std::vector<ImageBox>>& boxes,
                                   const std::vector<std::vector<ImageBox>>& ignored,
                                   const CnnModelHeader& header, std::int64_t output_height,
                                   std::int64_t output_width);

/// CenterNet's penalty-reduced focal loss on the heat map plus L1 on the box at its centres,
/// each per object. @return {total, heat part, box part}
[[nodiscard]] std::array<torch::Tensor, 3> loss(const torch::Tensor& output,
                                                const Targets& targets);

/// @brief A model file's header and its network, the weights read into it (in training mode).
/// @throws IoError when the file cannot be read; FormatError for a file that is not a model, of
/// another format version or input channels, or whose weights do not fit its header.
[[nodiscard]] std::pair<CnnModelHeader, CentreNetLite> load_model(
    const std::filesystem::path& path);

}  // namespace evmocap::detect::cnn
