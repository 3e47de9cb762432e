#include <algorithm>
#include <climits>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/core/image_box.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <string>

#include "time_grid.hpp"

namespace evmocap::detect {
namespace {

constexpr double kSplitAspect = 1.15;   // a box this much longer than wide is two drones?
constexpr double kSplitValley = 0.35;   // yes, where its votes across fall this low between them
constexpr double kMinPartLength = 0.7;  // and each part is this long for its width
constexpr double kLastInside = 0.6;     // a last window's box this much inside a cluster is in it
constexpr double kLastMinShare = 0.1;   // and a drone of it if it had this share of its votes
constexpr std::uint32_t kLastMinAge = 10;  // and had been a box of its own this many windows
constexpr double kLastMaxAspect = 1.5;  // and about square, as a drone's box (not a piece of one)
constexpr double kStackedShare = 0.75;  // two boxes overlapping this much: one drone over another

[[nodiscard]] ImageBox image_box(const Detection& d) {
  return {d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px};
}

}  // namespace

RotorDetector::RotorDetector(RotorDetectorConfig config)
    : config_(config),
      blade_pass_(static_cast<std::size_t>(config.sensor.width) * config.sensor.height,
                  config.min_blade_pass_hz, config.max_blade_pass_hz, config.period_tolerance) {
  if (config_.sensor.width == 0 || config_.sensor.height == 0)
    throw ConfigError("sensor", "the sensor's size is not known");
  if (config_.window_us <= 0) throw ConfigError("window_us", "must be positive");
  if (config_.window_us > 10'000'000) throw ConfigError("window_us", "must be at most 10 s");
  if (config_.cell_px <= 0) throw ConfigError("cell_px", "must be positive");
  if (!(config_.merge_gap_px >= 0.0)) throw ConfigError("merge_gap_px", "must be >= 0");
  if (!(config_.score_votes > 0.0)) throw ConfigError("score_votes", "must be positive");
  if (!(config_.min_score >= 0.0 && config_.min_score <= 1.0))
    throw ConfigError("min_score", "must lie in [0, 1]");
  min_cell_votes_ = static_cast<std::uint32_t>(
      std::max(1.0, std::round(config_.min_cell_votes_per_20ms *
                               static_cast<double>(config_.window_us) / 20000.0)));
  cell_columns_ = (config_.sensor.width + config_.cell_px - 1) / config_.cell_px;
  cell_rows_ = (config_.sensor.height + config_.cell_px - 1) / config_.cell_px;
  cell_column_of_x_.resize(config_.sensor.width);
  for (std::uint32_t x = 0; x < config_.sensor.width; ++x)
    cell_column_of_x_[x] = x / static_cast<std::uint32_t>(config_.cell_px);
  cell_row_of_y_.resize(config_.sensor.height);
  for (std::uint32_t y = 0; y < config_.sensor.height; ++y)
    cell_row_of_y_[y] =
        y / static_cast<std::uint32_t>(config_.cell_px) * static_cast<std::uint32_t>(cell_columns_);
  const std::size_t cells =
      static_cast<std::size_t>(cell_columns_) * static_cast<std::size_t>(cell_rows_);
  votes_.assign(cells, 0);
  late_votes_.assign(cells, 0);
  voter_.assign(cells, kNoVoter);
  shown_votes_.assign(cells, 0);
  labels_.assign(cells, -1);
}

void RotorDetector::start(std::int64_t t_us) {
  started_ = true;
  window_end_us_ = floor_to(t_us, config_.window_us) + config_.window_us;
  late_from_us_ = window_end_us_ - config_.window_us / 2;
}

void RotorDetector::move_to(std::int64_t t_us) {
  if (t_us >= window_end_us_)
    window_end_us_ = floor_to(t_us, config_.window_us) + config_.window_us;
  late_from_us_ = window_end_us_ - config_.window_us / 2;
}

void RotorDetector::close_window() {
  detections_.clear();
  members_.clear();
  // Drones: rotor cells at most `merge_gap_px` apart (a quadrotor's rotor discs about touch).
  const int reach = 1 + static_cast<int>(config_.merge_gap_px / config_.cell_px);
  std::fill(labels_.begin(), labels_.end(), -1);
  const auto is_rotor = [&](std::size_t cell) { return votes_[cell] >= min_cell_votes_; };
  // A cell whose votes all come from one pixel (a hot pixel blinking, or a disc's rim) joins
  // only a cell it touches that many pixels voted in: hot pixels neither make a drone nor grow
  // one's box across the gap.
  const auto swept = [&](std::size_t cell) { return voter_[cell] == kManyVoters; };
  std::vector<std::pair<std::size_t, std::size_t>>& clusters = clusters_;
  clusters.clear();
  for (std::size_t seed = 0; seed < votes_.size(); ++seed) {
    if (!is_rotor(seed) || !swept(seed) || labels_[seed] >= 0) continue;
    const std::size_t first = members_.size();
    labels_[seed] = static_cast<std::int32_t>(clusters.size());
    stack_.assign(1, seed);
    while (!stack_.empty()) {
      const std::size_t cell = stack_.back();
      stack_.pop_back();
      members_.push_back(cell);
      if (!swept(cell)) continue;
      const int column = static_cast<int>(cell % static_cast<std::size_t>(cell_columns_));
      const int row = static_cast<int>(cell / static_cast<std::size_t>(cell_columns_));
      for (int r = std::max(0, row - reach); r <= std::min(cell_rows_ - 1, row + reach); ++r)
        for (int c = std::max(0, column - reach); c <= std::min(cell_columns_ - 1, column + reach);
             ++c) {
          const auto other = static_cast<std::size_t>(r * cell_columns_ + c);
          const bool touching = std::abs(r - row) <= 1 && std::abs(c - column) <= 1;
          if (labels_[other] < 0 && is_rotor(other) && (swept(other) || touching)) {
            labels_[other] = labels_[seed];
            stack_.push_back(other);
          }
        }
    }
    clusters.emplace_back(first, members_.size());
  }
  for (const auto& [first, last] : clusters)
    split_by_last_window(std::span(members_).subspan(first, last - first));
  // How many windows each box has been seen as a drone of its own: its last window's box
  // (overlapping it most) had one fewer.
  ages_.assign(detections_.size(), 1);
  for (std::size_t i = 0; i < detections_.size(); ++i) {
    double best = 0.3;
    for (std::size_t k = 0; k < last_window_.size(); ++k) {
      const double overlap =
          intersection_over_union(image_box(detections_[i]), image_box(last_window_[k]));
      if (overlap > best) {
        best = overlap;
        ages_[i] = last_ages_[k] + 1;
      }
    }
  }
  last_window_ = detections_;
  last_ages_.swap(ages_);
  std::sort(detections_.begin(), detections_.end(),
            [](const Detection& a, const Detection& b) { return a.score > b.score; });
  shown_votes_.swap(votes_);
  std::fill(votes_.begin(), votes_.end(), 0u);
  std::fill(late_votes_.begin(), late_votes_.end(), 0u);
  std::fill(voter_.begin(), voter_.end(), kNoVoter);
  window_events_ = 0;
}

void RotorDetector::split_by_last_window(std::span<std::size_t> cells) {
  // Drones that were apart in the last window and now make one cluster (one flying under or
  // beside another): the cluster's cells go to the nearest of their last boxes, each a drone.
  const auto column_of = [&](std::size_t c) {
    return static_cast<int>(c % static_cast<std::size_t>(cell_columns_));
  };
  const auto row_of = [&](std::size_t c) {
    return static_cast<int>(c / static_cast<std::size_t>(cell_columns_));
  };
  double x_min = 1e300;
  double y_min = 1e300;
  double x_max = -1e300;
  double y_max = -1e300;
  const double cell = config_.cell_px;
  for (const std::size_t c : cells) {
    x_min = std::min(x_min, column_of(c) * cell);
    y_min = std::min(y_min, row_of(c) * cell);
    x_max = std::max(x_max, (column_of(c) + 1) * cell);
    y_max = std::max(y_max, (row_of(c) + 1) * cell);
  }
  inside_.clear();
  const auto cluster_votes = static_cast<double>(total_votes(cells));
  for (std::size_t i = 0; i < last_window_.size(); ++i) {
    const Detection& d = last_window_[i];
    const double w = std::min(d.x_max_px, x_max + config_.margin_px) -
                     std::max(d.x_min_px, x_min - config_.margin_px);
    const double h = std::min(d.y_max_px, y_max + config_.margin_px) -
                     std::max(d.y_min_px, y_min - config_.margin_px);
    const double area = (d.x_max_px - d.x_min_px) * (d.y_max_px - d.y_min_px);
    if (w > 0.0 && h > 0.0 && w * h >= kLastInside * area &&
        d.votes >= kLastMinShare * cluster_votes && last_ages_[i] >= kLastMinAge &&
        std::max(d.x_max_px - d.x_min_px, d.y_max_px - d.y_min_px) <=
            kLastMaxAspect * std::min(d.x_max_px - d.x_min_px, d.y_max_px - d.y_min_px))
      inside_.push_back(i);
  }
  // One drone mostly over another: which cells are whose is a guess that would go on from
  // window to window; one box, the tracker's to part by their sizes.
  bool stacked = false;
  for (std::size_t i = 0; i < inside_.size(); ++i)
    for (std::size_t k = i + 1; k < inside_.size(); ++k) {
      const ImageBox a = image_box(last_window_[inside_[i]]);
      const ImageBox b = image_box(last_window_[inside_[k]]);
      const double shared = intersection_area_px2(a, b);
      if (shared > 0.0 && shared >= kStackedShare * std::min(a.area_px2(), b.area_px2()))
        stacked = true;
    }
  if (inside_.size() < 2 || stacked) {
    emit(cells, 0);
    return;
  }
  // The cluster's box as emit() would draw it.
  const double cluster_x_min = std::max(0.0, x_min - config_.margin_px);
  const double cluster_y_min = std::max(0.0, y_min - config_.margin_px);
  const double cluster_x_max = std::min<double>(config_.sensor.width, x_max + config_.margin_px);
  const double cluster_y_max = std::min<double>(config_.sensor.height, y_max + config_.margin_px);
  // Nearest in units of each box's size, so that a small drone beside a large one keeps its
  // own cells.
  const auto owner = [&](std::size_t c) {
    const double x = (column_of(c) + 0.5) * cell;
    const double y = (row_of(c) + 0.5) * cell;
    std::size_t best = 0;
    double best_distance = 1e300;
    for (std::size_t k = 0; k < inside_.size(); ++k) {
      const Detection& d = last_window_[inside_[k]];
      const double size = std::max(d.x_max_px - d.x_min_px, d.y_max_px - d.y_min_px);
      const double dx = x - 0.5 * (d.x_min_px + d.x_max_px);
      const double dy = y - 0.5 * (d.y_min_px + d.y_max_px);
      const double distance = std::sqrt(dx * dx + dy * dy) / std::max(size, 1.0);
      if (distance < best_distance) {
        best_distance = distance;
        best = k;
      }
    }
    return best;
  };
  std::sort(cells.begin(), cells.end(),
            [&](std::size_t a, std::size_t b) { return owner(a) < owner(b); });
  for (std::size_t i = 0; i < cells.size();) {
    std::size_t j = i;
    const std::size_t k = owner(cells[i]);
    while (j < cells.size() && owner(cells[j]) == k) ++j;
    // No further cut (the split is the last window's); the part's box keeps the last box's
    // size and sits on the cluster's outer edges where the part reaches them: where two drones
    // overlap, which cells are whose is a guess.
    const std::size_t before = detections_.size();
    emit(cells.subspan(i, j - i), 3);
    if (detections_.size() > before) {
      Detection& part = detections_.back();
      const Detection& last = last_window_[inside_[k]];
      const auto place = [](double& low, double& high, double cluster_low, double cluster_high,
                            double size) {
        const bool at_low = low <= cluster_low + 0.5;
        const bool at_high = high >= cluster_high - 0.5;
        if (at_low && !at_high) {
          high = std::min(cluster_high, low + size);
        } else if (at_high && !at_low) {
          low = std::max(cluster_low, high - size);
        } else if (!at_low && !at_high) {
          const double middle = 0.5 * (low + high);
          low = std::max(cluster_low, middle - 0.5 * size);
          high = std::min(cluster_high, middle + 0.5 * size);
        }
      };
      place(part.x_min_px, part.x_max_px, cluster_x_min, cluster_x_max,
            last.x_max_px - last.x_min_px);
      place(part.y_min_px, part.y_max_px, cluster_y_min, cluster_y_max,
            last.y_max_px - last.y_min_px);
    }
    i = j;
  }
}

std::uint64_t RotorDetector::total_votes(std::span<const std::size_t> cells) const {
  std::uint64_t votes = 0;
  for (const std::size_t c : cells) votes += votes_[c];
  return votes;
}

void RotorDetector::emit(std::span<std::size_t> cells, int depth) {
  int column_min = cell_columns_;
  int column_max = -1;
  int row_min = cell_rows_;
  int row_max = -1;
  std::uint64_t votes = 0;
  const auto column_of = [&](std::size_t c) {
    return static_cast<int>(c % static_cast<std::size_t>(cell_columns_));
  };
  const auto row_of = [&](std::size_t c) {
    return static_cast<int>(c / static_cast<std::size_t>(cell_columns_));
  };
  for (const std::size_t c : cells) {
    column_min = std::min(column_min, column_of(c));
    column_max = std::max(column_max, column_of(c));
    row_min = std::min(row_min, row_of(c));
    row_max = std::max(row_max, row_of(c));
    votes += votes_[c];
  }
  const int width = column_max - column_min + 1;
  const int height = row_max - row_min + 1;
  // A drone's box is about square: a long one is two drones side by side in the image (one
  // under the other). It is cut where its votes, summed across it, are fewest, if that is a
  // valley between two drones' rotors.
  // A drone partly out of the image is cut short across the edge: its aspect says nothing.
  const bool along_columns = width > height;
  const bool cut_short = along_columns ? row_min == 0 || row_max == cell_rows_ - 1
                                       : column_min == 0 || column_max == cell_columns_ - 1;
  if (depth < 3 && !cut_short &&
      std::max(width, height) >= kSplitAspect * std::min(width, height) &&
      std::max(width, height) >= 6) {
    const int low = along_columns ? column_min : row_min;
    const int length = std::max(width, height);
    profile_.assign(static_cast<std::size_t>(length), 0.0);
    for (const std::size_t c : cells)
      profile_[static_cast<std::size_t>((along_columns ? column_of(c) : row_of(c)) - low)] +=
          votes_[c];
    int cut = -1;
    double cut_votes = 0.0;
    for (int i = length / 5; i < length - length / 5; ++i)
      if (cut < 0 || profile_[static_cast<std::size_t>(i)] < cut_votes) {
        cut = i;
        cut_votes = profile_[static_cast<std::size_t>(i)];
      }
    const double left_peak = *std::max_element(profile_.begin(), profile_.begin() + cut);
    const double right_peak = *std::max_element(profile_.begin() + cut + 1, profile_.end());
    if (cut > 0 && cut_votes <= kSplitValley * std::min(left_peak, right_peak)) {
      const auto middle = std::partition(cells.begin(), cells.end(), [&](std::size_t c) {
        return (along_columns ? column_of(c) : row_of(c)) - low < cut;
      });
      const auto split = static_cast<std::size_t>(middle - cells.begin());
      // Each part a drone, or drones in a row: at least about as long as it is wide. A valley
      // that leaves a part much shorter than wide is a drone's own hub between its rotors.
      const auto drone_like = [&](std::span<const std::size_t> part) {
        int along_min = INT32_MAX;
        int along_max = INT32_MIN;
        int across_min = INT32_MAX;
        int across_max = INT32_MIN;
        for (const std::size_t c : part) {
          const int along = along_columns ? column_of(c) : row_of(c);
          const int across = along_columns ? row_of(c) : column_of(c);
          along_min = std::min(along_min, along);
          along_max = std::max(along_max, along);
          across_min = std::min(across_min, across);
          across_max = std::max(across_max, across);
        }
        return along_max - along_min + 1 >= kMinPartLength * (across_max - across_min + 1);
      };
      if (split > 0 && split < cells.size() && drone_like(cells.first(split)) &&
          drone_like(cells.subspan(split))) {
        emit(cells.first(split), depth + 1);
        emit(cells.subspan(split), depth + 1);
        return;
      }
    }
  }
  const double score = 1.0 - std::exp(-static_cast<double>(votes) / config_.score_votes);
  if (cells.size() < static_cast<std::size_t>(config_.min_cells) || score < config_.min_score)
    return;
  // The box: the cells a rotor still swept in the window's second half, where there are any,
  // so that a moving drone's box is not smeared back along its path.
  if (config_.box_from_late_half) {
    int late_column_min = cell_columns_;
    int late_column_max = -1;
    int late_row_min = cell_rows_;
    int late_row_max = -1;
    for (const std::size_t c : cells) {
      if (late_votes_[c] == 0) continue;
      late_column_min = std::min(late_column_min, column_of(c));
      late_column_max = std::max(late_column_max, column_of(c));
      late_row_min = std::min(late_row_min, row_of(c));
      late_row_max = std::max(late_row_max, row_of(c));
    }
    if (late_column_max >= 0) {
      column_min = late_column_min;
      column_max = late_column_max;
      row_min = late_row_min;
      row_max = late_row_max;
    }
  }
  const double cell = config_.cell_px;
  Detection d;
  d.t_us = window_end_us_;
  d.x_min_px = std::max(0.0, column_min * cell - config_.margin_px);
  d.y_min_px = std::max(0.0, row_min * cell - config_.margin_px);
  d.x_max_px = std::min<double>(config_.sensor.width, (column_max + 1) * cell + config_.margin_px);
  d.y_max_px = std::min<double>(config_.sensor.height, (row_max + 1) * cell + config_.margin_px);
  d.score = score;
  d.votes = static_cast<std::uint32_t>(std::min<std::uint64_t>(votes, UINT32_MAX));
  detections_.push_back(d);
}

}  // namespace evmocap::detect
