#pragma once

/// @file
/// Training data for the CNN detector: each window's CnnFrame (as bytes) with the true boxes at
/// its end. A true box less visible than `min_visible_fraction` (mostly hidden or out of the
/// image) is kept as one to ignore: neither to find nor to miss.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/core/image_box.hpp>
#include <evmocap/detect/cnn_input.hpp>
#include <span>
#include <vector>

namespace evmocap::detect {

/// Frames are kept as bytes: round(value x kCnnInputQuantum), at most 255.
inline constexpr float kCnnInputQuantum = 200.0f;

struct CnnSample {
  std::vector<std::uint8_t> input;  ///< kCnnInputChannels x height x width
  std::vector<ImageBox> boxes;      ///< drones to find
  std::vector<ImageBox> ignored;    ///< drones mostly hidden: neither to find nor to miss
};

struct CnnDataset {
  SensorGeometry sensor{};
  int downscale{4};
  std::int64_t window_us{20000};
  int width{0};  ///< of a frame, in cells
  int height{0};
  std::vector<CnnSample> samples;
};

/// @return a frame's values as a sample's bytes.
[[nodiscard]] std::vector<std::uint8_t> quantise(const CnnFrame& frame);

/// @brief Adds one stream's windows to a dataset.
///
/// The truth's times are taken as a grid (its median spacing): a window whose end lies within
/// half a window of a grid time gets the boxes listed at that time, none if none are (the truth
/// lists only bodies in view); other windows, and those outside the truth's span, are left out.
class CnnDatasetBuilder {
 public:
  /// `truths` need not be sorted. @throws ConfigError when `dataset` already holds frames of
  /// another sensor, downscale or window, or for a bad input configuration (as CnnInput).
  CnnDatasetBuilder(CnnDataset& dataset, const CnnInputConfig& config,
                    std::span<const TruthBox> truths, double min_visible_fraction = 0.5);

  void push(EventSpan events) {
    input_.push(events, [this](const CnnFrame& frame) { add(frame); });
  }
  void flush() {
    input_.flush([this](const CnnFrame& frame) { add(frame); });
  }
  [[nodiscard]] std::size_t added() const { return added_; }

 private:
  void add(const CnnFrame& frame);

  CnnDataset& dataset_;
  CnnInput input_;
  std::vector<TruthBox> truths_;  // by time
  double min_visible_fraction_;
  std::int64_t spacing_us_{0};  // of the truth's times
  std::size_t added_{0};
};

}  // namespace evmocap::detect
