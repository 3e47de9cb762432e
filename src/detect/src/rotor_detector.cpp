#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <string>

namespace evmocap::detect {
namespace {

std::int64_t floor_to(std::int64_t t, std::int64_t step) {
  const std::int64_t q = t / step;
  return (q * step > t ? q - 1 : q) * step;
}

}  // namespace

RotorDetector::RotorDetector(RotorDetectorConfig config) : config_(config) {
  if (config_.sensor.width == 0 || config_.sensor.height == 0)
    throw ConfigError("sensor", "the sensor's size is not known");
  if (config_.window_us <= 0) throw ConfigError("window_us", "must be positive");
  if (config_.window_us > 10'000'000) throw ConfigError("window_us", "must be at most 10 s");
  if (!(config_.min_blade_pass_hz > 0.0) ||
      !(config_.max_blade_pass_hz > config_.min_blade_pass_hz))
    throw ConfigError("blade_pass_hz", "needs 0 < min < max");
  if (!(config_.period_tolerance > 0.0 && config_.period_tolerance < 1.0))
    throw ConfigError("period_tolerance", "must lie in (0, 1)");
  if (config_.cell_px <= 0) throw ConfigError("cell_px", "must be positive");
  if (!(config_.merge_gap_px >= 0.0)) throw ConfigError("merge_gap_px", "must be >= 0");
  if (!(config_.score_votes > 0.0)) throw ConfigError("score_votes", "must be positive");
  min_period_us_ = static_cast<std::uint32_t>(std::floor(1e6 / config_.max_blade_pass_hz));
  max_period_us_ = static_cast<std::uint32_t>(std::ceil(1e6 / config_.min_blade_pass_hz));
  tolerance_ = config_.period_tolerance;
  min_cell_votes_ = static_cast<std::uint32_t>(std::max(
      1.0, std::round(config_.min_cell_votes_per_20ms * static_cast<double>(config_.window_us) /
                      20000.0)));
  cell_columns_ = (config_.sensor.width + config_.cell_px - 1) / config_.cell_px;
  cell_rows_ = (config_.sensor.height + config_.cell_px - 1) / config_.cell_px;
  cell_column_of_x_.resize(config_.sensor.width);
  for (std::uint32_t x = 0; x < config_.sensor.width; ++x)
    cell_column_of_x_[x] = x / static_cast<std::uint32_t>(config_.cell_px);
  cell_row_of_y_.resize(config_.sensor.height);
  for (std::uint32_t y = 0; y < config_.sensor.height; ++y)
    cell_row_of_y_[y] = y / static_cast<std::uint32_t>(config_.cell_px) *
                        static_cast<std::uint32_t>(cell_columns_);
  const std::size_t pixels =
      static_cast<std::size_t>(config_.sensor.width) * config_.sensor.height;
  polarity_.assign(pixels, 2);
  last_rise_.assign(pixels, 0);
  period_.assign(pixels, 0);
  const std::size_t cells =
      static_cast<std::size_t>(cell_columns_) * static_cast<std::size_t>(cell_rows_);
  votes_.assign(cells, 0);
  shown_votes_.assign(cells, 0);
  labels_.assign(cells, -1);
}

void RotorDetector::start(std::int64_t t_us) {
  started_ = true;
  window_end_us_ = floor_to(t_us, config_.window_us) + config_.window_us;
}

void RotorDetector::move_to(std::int64_t t_us) {
  if (t_us >= window_end_us_) window_end_us_ = floor_to(t_us, config_.window_us) + config_.window_us;
}

void RotorDetector::close_window() {
  detections_.clear();
  blobs_.clear();
  // Drones: rotor cells at most `merge_gap_px` apart (a quadrotor's rotor discs about touch).
  const int reach = 1 + static_cast<int>(config_.merge_gap_px / config_.cell_px);
  std::fill(labels_.begin(), labels_.end(), -1);
  const auto is_rotor = [&](std::size_t cell) { return votes_[cell] >= min_cell_votes_; };
  for (std::size_t seed = 0; seed < votes_.size(); ++seed) {
    if (!is_rotor(seed) || labels_[seed] >= 0) continue;
    Blob blob{cell_columns_, -1, cell_rows_, -1, 0, 0};
    labels_[seed] = static_cast<std::int32_t>(blobs_.size());
    stack_.assign(1, seed);
    while (!stack_.empty()) {
      const std::size_t cell = stack_.back();
      stack_.pop_back();
      const int column = static_cast<int>(cell % static_cast<std::size_t>(cell_columns_));
      const int row = static_cast<int>(cell / static_cast<std::size_t>(cell_columns_));
      blob.column_min = std::min(blob.column_min, column);
      blob.column_max = std::max(blob.column_max, column);
      blob.row_min = std::min(blob.row_min, row);
      blob.row_max = std::max(blob.row_max, row);
      blob.votes += votes_[cell];
      ++blob.cells;
      for (int r = std::max(0, row - reach); r <= std::min(cell_rows_ - 1, row + reach); ++r)
        for (int c = std::max(0, column - reach); c <= std::min(cell_columns_ - 1, column + reach);
             ++c) {
          const auto other = static_cast<std::size_t>(r * cell_columns_ + c);
          if (labels_[other] < 0 && is_rotor(other)) {
            labels_[other] = labels_[seed];
            stack_.push_back(other);
          }
        }
    }
    blobs_.push_back(blob);
  }
  for (const Blob& blob : blobs_) {
    const double score = 1.0 - std::exp(-static_cast<double>(blob.votes) / config_.score_votes);
    if (blob.cells < config_.min_cells || score < config_.min_score) continue;
    const double cell = config_.cell_px;
    Detection d;
    d.t_us = window_end_us_;
    d.x_min_px = std::max(0.0, blob.column_min * cell - config_.margin_px);
    d.y_min_px = std::max(0.0, blob.row_min * cell - config_.margin_px);
    d.x_max_px =
        std::min<double>(config_.sensor.width, (blob.column_max + 1) * cell + config_.margin_px);
    d.y_max_px =
        std::min<double>(config_.sensor.height, (blob.row_max + 1) * cell + config_.margin_px);
    d.score = score;
    d.votes = static_cast<std::uint32_t>(std::min<std::uint64_t>(blob.votes, UINT32_MAX));
    detections_.push_back(d);
  }
  std::sort(detections_.begin(), detections_.end(),
            [](const Detection& a, const Detection& b) { return a.score > b.score; });
  shown_votes_.swap(votes_);
  std::fill(votes_.begin(), votes_.end(), 0u);
  window_events_ = 0;
}

}  // namespace evmocap::detect
