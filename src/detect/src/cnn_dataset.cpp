#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_dataset.hpp>

namespace evmocap::detect {

std::vector<std::uint8_t> quantise(const CnnFrame& frame) {
  std::vector<std::uint8_t> bytes(frame.values.size());
  for (std::size_t i = 0; i < bytes.size(); ++i)
    bytes[i] = static_cast<std::uint8_t>(
        std::clamp(std::lround(frame.values[i] * kCnnInputQuantum), 0L, 255L));
  return bytes;
}

CnnDatasetBuilder::CnnDatasetBuilder(CnnDataset& dataset, const CnnInputConfig& config,
                                     std::span<const TruthBox> truths, double min_visible_fraction)
    : dataset_(dataset),
      input_(config),
      truths_(truths.begin(), truths.end()),
      min_visible_fraction_(min_visible_fraction) {
  if (dataset_.samples.empty()) {
    dataset_.sensor = config.sensor;
    dataset_.downscale = config.downscale;
    dataset_.window_us = config.window_us;
    dataset_.width = input_.width();
    dataset_.height = input_.height();
  } else if (dataset_.sensor != config.sensor || dataset_.downscale != config.downscale ||
             dataset_.window_us != config.window_us) {
    throw ConfigError("data", "every recording must have the same sensor size and window");
  }
  std::stable_sort(truths_.begin(), truths_.end(),
                   [](const TruthBox& a, const TruthBox& b) { return a.t_us < b.t_us; });
  std::vector<std::int64_t> steps_us;
  for (std::size_t i = 1; i < truths_.size(); ++i)
    if (truths_[i].t_us > truths_[i - 1].t_us)
      steps_us.push_back(truths_[i].t_us - truths_[i - 1].t_us);
  if (!steps_us.empty()) {
    std::nth_element(steps_us.begin(),
                     steps_us.begin() + static_cast<std::ptrdiff_t>(steps_us.size() / 2),
                     steps_us.end());
    spacing_us_ = steps_us[steps_us.size() / 2];
  }
}

void CnnDatasetBuilder::add(const CnnFrame& frame) {
  if (truths_.empty()) return;
  const std::int64_t half_window_us = input_.config().window_us / 2;
  const std::int64_t first_us = truths_.front().t_us;
  const std::int64_t last_us = truths_.back().t_us;
  if (frame.t_end_us < first_us - half_window_us || frame.t_end_us > last_us + half_window_us)
    return;
  // The truth's time grid: the nearest grid time within half a window, or no label.
  std::int64_t grid_us = first_us;
  if (spacing_us_ > 0) {
    const double k = std::round(static_cast<double>(frame.t_end_us - first_us) /
                                static_cast<double>(spacing_us_));
    grid_us = first_us + static_cast<std::int64_t>(k) * spacing_us_;
  }
  if (std::llabs(grid_us - frame.t_end_us) > half_window_us) return;
  const std::int64_t tolerance_us = spacing_us_ / 4;
  CnnSample sample;
  const auto first =
      std::lower_bound(truths_.begin(), truths_.end(), grid_us - tolerance_us,
                       [](const TruthBox& truth, std::int64_t t_us) { return truth.t_us < t_us; });
  for (auto it = first; it != truths_.end() && it->t_us <= grid_us + tolerance_us; ++it)
    (it->visible_fraction >= min_visible_fraction_ ? sample.boxes : sample.ignored)
        .push_back(it->box);
  sample.input = quantise(frame);
  dataset_.samples.push_back(std::move(sample));
  ++added_;
}

}  // namespace evmocap::detect
