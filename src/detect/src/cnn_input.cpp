#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_input.hpp>

#include "time_grid.hpp"

namespace evmocap::detect {

CnnInput::CnnInput(CnnInputConfig config)
    : config_(config),
      blade_pass_(static_cast<std::size_t>(config.sensor.width) * config.sensor.height,
                  config.min_blade_pass_hz, config.max_blade_pass_hz, config.period_tolerance) {
  if (config_.sensor.width == 0 || config_.sensor.height == 0)
    throw ConfigError("sensor", "the sensor's size is not known");
  if (config_.window_us <= 0 || config_.window_us > 10'000'000)
    throw ConfigError("window_us", "must lie in (0, 10 s]");
  if (config_.phase_us < 0 || config_.phase_us >= config_.window_us)
    throw ConfigError("phase_us", "must lie in [0, window_us)");
  if (config_.downscale < 1 || config_.downscale > 64)
    throw ConfigError("downscale", "must lie in [1, 64]");
  count_scale_ = static_cast<float>(20000.0 / static_cast<double>(config_.window_us));
  width_ = (config_.sensor.width + config_.downscale - 1) / config_.downscale;
  height_ = (config_.sensor.height + config_.downscale - 1) / config_.downscale;
  plane_ = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  cell_column_of_x_.resize(config_.sensor.width);
  for (std::size_t x = 0; x < cell_column_of_x_.size(); ++x)
    cell_column_of_x_[x] =
        static_cast<std::uint32_t>(x / static_cast<std::size_t>(config_.downscale));
  cell_row_offset_of_y_.resize(config_.sensor.height);
  for (std::size_t y = 0; y < cell_row_offset_of_y_.size(); ++y)
    cell_row_offset_of_y_[y] = static_cast<std::uint32_t>(
        y / static_cast<std::size_t>(config_.downscale) * static_cast<std::size_t>(width_));
  counts_.assign(plane_ * kCnnInputChannels, 0);
  frame_.assign(plane_ * kCnnInputChannels, 0.0f);
}

void CnnInput::start(std::int64_t t_us) {
  started_ = true;
  window_end_us_ =
      floor_to(t_us - config_.phase_us, config_.window_us) + config_.window_us + config_.phase_us;
}

void CnnInput::move_to(std::int64_t t_us) {
  window_events_ = 0;
  if (t_us >= window_end_us_)
    window_end_us_ =
        floor_to(t_us - config_.phase_us, config_.window_us) + config_.window_us + config_.phase_us;
}

void CnnInput::make_frame() {
  // log(1 + c) / log(256): a full cell of a 4 x 4 block firing a dozen times is about 1.
  const float inverse_log = 1.0f / std::log(static_cast<float>(kCnnCountLogBase));
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    frame_[i] = counts_[i] == 0
                    ? 0.0f
                    : std::log1p(static_cast<float>(counts_[i]) * count_scale_) * inverse_log;
  }
  std::fill(counts_.begin(), counts_.end(), 0u);
}

}  // namespace evmocap::detect
