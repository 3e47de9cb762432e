#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/event_frames.hpp>
#include <limits>
#include <string>

#include "time_grid.hpp"

namespace evmocap::detect {
namespace {

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::min();

}  // namespace

std::string_view to_string(FrameKind kind) {
  switch (kind) {
    case FrameKind::kPolarityHistogram:
      return "histogram";
    case FrameKind::kTimeSurface:
      return "time-surface";
    case FrameKind::kTimeBins:
      return "time-bins";
  }
  return "?";
}

FrameKind frame_kind_from_string(std::string_view name) {
  for (const FrameKind kind :
       {FrameKind::kPolarityHistogram, FrameKind::kTimeSurface, FrameKind::kTimeBins})
    if (name == to_string(kind)) return kind;
  throw ConfigError("frame kind",
                    "'" + std::string(name) + "' is none of histogram, time-surface, time-bins");
}

EventFrameBuilder::EventFrameBuilder(EventFrameConfig config) : config_(config) {
  if (config_.sensor.width == 0 || config_.sensor.height == 0)
    throw ConfigError("sensor", "the sensor's size is not known");
  if (config_.window_us <= 0) throw ConfigError("window_us", "must be positive");
  if (config_.stride_us <= 0) throw ConfigError("stride_us", "must be positive");
  if (config_.downscale <= 0) throw ConfigError("downscale", "must be positive");
  if (!(config_.time_surface_tau_us > 0.0))
    throw ConfigError("time_surface_tau_us", "must be positive");
  if (config_.stride_us > config_.window_us)
    throw ConfigError("stride_us", "longer than the window: events between windows would be lost");
  if (config_.kind == FrameKind::kTimeBins) {
    if (config_.time_bins <= 0) throw ConfigError("time_bins", "must be positive");
    if (config_.window_us % config_.time_bins != 0)
      throw ConfigError("time_bins", "the window (" + std::to_string(config_.window_us) +
                                         " us) is not a whole number of bins");
    part_us_ = config_.window_us / config_.time_bins;
  } else {
    part_us_ = config_.stride_us;
  }
  if (config_.stride_us % part_us_ != 0 || config_.window_us % part_us_ != 0)
    throw ConfigError("stride_us", "the window (" + std::to_string(config_.window_us) +
                                       " us) and the stride (" + std::to_string(config_.stride_us) +
                                       " us) must be whole numbers of " + std::to_string(part_us_) +
                                       " us");
  parts_per_window_ = static_cast<std::size_t>(config_.window_us / part_us_);
  width_ = (config_.sensor.width + config_.downscale - 1) / config_.downscale;
  height_ = (config_.sensor.height + config_.downscale - 1) / config_.downscale;
  plane_ = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  channels_ = config_.kind == FrameKind::kTimeBins ? 2 * config_.time_bins : 2;
  column_of_x_.resize(config_.sensor.width);
  for (std::uint32_t x = 0; x < config_.sensor.width; ++x)
    column_of_x_[x] = x / static_cast<std::uint32_t>(config_.downscale);
  row_offset_of_y_.resize(config_.sensor.height);
  for (std::uint32_t y = 0; y < config_.sensor.height; ++y)
    row_offset_of_y_[y] =
        y / static_cast<std::uint32_t>(config_.downscale) * static_cast<std::uint32_t>(width_);
  ring_events_.assign(parts_per_window_, 0);
  if (config_.kind == FrameKind::kTimeSurface) {
    newest_us_.assign(2 * plane_, kNever);
  } else {
    part_.assign(2 * plane_, 0.0f);
    ring_.assign(parts_per_window_, std::vector<float>(2 * plane_, 0.0f));
  }
  if (config_.kind == FrameKind::kPolarityHistogram) sum_.assign(2 * plane_, 0.0f);
  if (config_.kind != FrameKind::kPolarityHistogram)
    frame_.assign(static_cast<std::size_t>(channels_) * plane_, 0.0f);
  // Time bins without overlap: each bin is counted where the frame holds it, with no copy.
  direct_ = config_.kind == FrameKind::kTimeBins && config_.stride_us == config_.window_us;
  if (direct_) {
    part_.clear();
    ring_.clear();
  }
  part_data_ = direct_ ? frame_.data() : part_.data();
}

void EventFrameBuilder::open_part() {
  if (!direct_) {
    part_data_ = part_.data();
    return;
  }
  const std::int64_t part_begin_us = part_end_us_ - part_us_;
  const auto bin = static_cast<std::size_t>(
      (part_begin_us - floor_to(part_begin_us, config_.window_us)) / part_us_);
  if (bin == 0) std::fill(frame_.begin(), frame_.end(), 0.0f);  // the last frame was taken
  part_data_ = frame_.data() + 2 * bin * plane_;
}

void EventFrameBuilder::start(std::int64_t t_us) {
  started_ = true;
  part_end_us_ = floor_to(t_us, part_us_) + part_us_;
  last_t_us_ = t_us;
  open_part();
}

bool EventFrameBuilder::close_part() {
  // The oldest part leaves the window, the one just closed joins it.
  window_events_ -= ring_events_[ring_head_];
  ring_events_[ring_head_] = part_events_;
  window_events_ += part_events_;
  part_events_ = 0;
  if (config_.kind != FrameKind::kTimeSurface && !direct_) {
    std::vector<float>& oldest = ring_[ring_head_];
    if (config_.kind == FrameKind::kPolarityHistogram)
      for (std::size_t i = 0; i < sum_.size(); ++i) sum_[i] += part_[i] - oldest[i];
    oldest.swap(part_);
    std::fill(part_.begin(), part_.end(), 0.0f);
  }
  ring_head_ = (ring_head_ + 1) % parts_per_window_;
  return floor_to(part_end_us_, config_.stride_us) == part_end_us_;
}

void EventFrameBuilder::skip_to(std::int64_t t_us) {
  // Every part in the ring is empty (and zero): only the time moves on.
  part_end_us_ = floor_to(t_us, part_us_) + part_us_;
  if (direct_) std::fill(frame_.begin(), frame_.end(), 0.0f);
  open_part();
}

EventFrame EventFrameBuilder::make_frame() {
  EventFrame frame;
  frame.t_end_us = part_end_us_;
  frame.t_begin_us = part_end_us_ - config_.window_us;
  frame.events = window_events_;
  frame.channels = channels_;
  frame.width = width_;
  frame.height = height_;
  switch (config_.kind) {
    case FrameKind::kPolarityHistogram:
      frame.values = sum_;
      break;
    case FrameKind::kTimeBins: {
      if (direct_) {
        frame.values = frame_;
        break;
      }
      // ring_head_ is now the oldest part: bins in time order, each ON then OFF.
      for (std::size_t b = 0; b < parts_per_window_; ++b) {
        const std::vector<float>& bin = ring_[(ring_head_ + b) % parts_per_window_];
        for (std::size_t polarity = 0; polarity < 2; ++polarity)
          std::copy_n(bin.begin() + static_cast<std::ptrdiff_t>(polarity * plane_), plane_,
                      frame_.begin() + static_cast<std::ptrdiff_t>((2 * b + polarity) * plane_));
      }
      frame.values = frame_;
      break;
    }
    case FrameKind::kTimeSurface: {
      // In float, and none past 30 tau (below 1e-13): the exponential is most of a frame's cost.
      const auto rate = static_cast<float>(1.0 / config_.time_surface_tau_us);
      const std::int64_t forgotten_us =
          part_end_us_ - static_cast<std::int64_t>(30.0 * config_.time_surface_tau_us);
      for (std::size_t i = 0; i < newest_us_.size(); ++i) {
        const std::int64_t newest = newest_us_[i];
        frame_[i] = newest <= forgotten_us
                        ? 0.0f
                        : std::exp(-static_cast<float>(part_end_us_ - newest) * rate);
      }
      frame.values = frame_;
      break;
    }
  }
  return frame;
}

}  // namespace evmocap::detect
