#include <algorithm>
#include <climits>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/core/image_box.hpp>
#include <evmocap/detect/hidden_drones.hpp>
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
// and about square, as a drone's box is (about_square, hidden_drones.hpp)
constexpr double kStackedShare = 0.75;    // two boxes overlapping this much: one drone over another
constexpr double kKeptMaxShare = 0.6;     // a drone under one this much larger keeps a box
constexpr double kDistinctIou = 0.85;     // or one of its size, their boxes no closer than this
constexpr double kRepeatIou = 0.8;        // a kept box this close to another box repeats it
constexpr double kEmergingAspect = 1.25;  // a cluster this long holds a drone coming out from under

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
  if (config_.keep_hidden_us < 0) throw ConfigError("keep_hidden_us", "must be >= 0 (0: off)");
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
  kept_from_.clear();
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
  update_known_drones();
  std::sort(detections_.begin(), detections_.end(),
            [](const Detection& a, const Detection& b) { return a.score > b.score; });
  shown_votes_.swap(votes_);
  std::fill(votes_.begin(), votes_.end(), 0u);
  std::fill(late_votes_.begin(), late_votes_.end(), 0u);
  std::fill(voter_.begin(), voter_.end(), kNoVoter);
  window_events_ = 0;
}

Detection RotorDetector::predicted(const KnownDrone& drone) const {
  Detection box = drone.box;
  if (drone.hidden_since_us < 0) return box;
  const double dt_s = static_cast<double>(window_end_us_ - drone.box.t_us) * 1e-6;
  const double dx = drone.vx_px_s * dt_s;
  const double dy = drone.vy_px_s * dt_s;
  box.x_min_px += dx;
  box.x_max_px += dx;
  box.y_min_px += dy;
  box.y_max_px += dy;
  return box;
}

void RotorDetector::update_known_drones() {
  next_known_.clear();
  succeeded_.assign(known_.size(), 0);
  for (std::size_t i = 0; i < detections_.size(); ++i) {
    const Detection& d = detections_[i];
    if (kept_from_[i] >= 0) {
      const auto k = static_cast<std::size_t>(kept_from_[i]);
      KnownDrone kept = known_[k];
      if (kept.hidden_since_us < 0) kept.hidden_since_us = window_end_us_;
      next_known_.push_back(kept);
      succeeded_[k] = 1;
      continue;
    }
    // The known drone it overlaps most: it had been a box of its own one window fewer.
    KnownDrone next{d};
    double best = 0.3;
    std::size_t best_k = known_.size();
    for (std::size_t k = 0; k < known_.size(); ++k) {
      const double overlap = intersection_over_union(image_box(d), image_box(predicted(known_[k])));
      if (overlap > best) {
        best = overlap;
        best_k = k;
      }
    }
    if (best_k < known_.size()) {
      const KnownDrone& from = known_[best_k];
      next.age = from.age + 1;
      next.vx_px_s = from.vx_px_s;
      next.vy_px_s = from.vy_px_s;
      follow_box_speed(from.box, d, next.vx_px_s, next.vy_px_s);
      succeeded_[best_k] = 1;
    }
    next_known_.push_back(next);
  }
  // A drone that had been a box of its own and has none now, inside another's box (under or
  // over it, or merged with it): kept as hidden, moving at its last speed, while a box covers it.
  if (config_.keep_hidden_us > 0)
    for (std::size_t k = 0; k < known_.size(); ++k) {
      const KnownDrone& drone = known_[k];
      if (succeeded_[k] || drone.age < kLastMinAge || !about_square(drone.box)) continue;
      const std::int64_t since =
          drone.hidden_since_us >= 0 ? drone.hidden_since_us : window_end_us_;
      if (window_end_us_ - since > config_.keep_hidden_us) continue;
      const ImageBox box = image_box(predicted(drone));
      const bool covered =
          std::any_of(detections_.begin(), detections_.end(), [&](const Detection& d) {
            return intersection_area_px2(box, image_box(d)) >= kLastInside * box.area_px2();
          });
      if (!covered) continue;
      const bool repeats =
          std::any_of(next_known_.begin(), next_known_.end(), [&](const KnownDrone& other) {
            return other.hidden_since_us >= 0 &&
                   intersection_over_union(box, image_box(predicted(other))) > kRepeatIou;
          });
      if (repeats) continue;
      KnownDrone hidden = drone;
      hidden.hidden_since_us = since;
      next_known_.push_back(hidden);
    }
  known_.swap(next_known_);
}

void RotorDetector::split_by_last_window(std::span<std::size_t> cells) {
  // Drones that were apart in the last window and now make one cluster (one flying under or
  // beside another): the cluster's cells go to the nearest of their last boxes, each a drone.
  double x_min = 1e300;
  double y_min = 1e300;
  double x_max = -1e300;
  double y_max = -1e300;
  const double cell = config_.cell_px;
  for (const std::size_t c : cells) {
    x_min = std::min(x_min, cell_column(c) * cell);
    y_min = std::min(y_min, cell_row(c) * cell);
    x_max = std::max(x_max, (cell_column(c) + 1) * cell);
    y_max = std::max(y_max, (cell_row(c) + 1) * cell);
  }
  inside_.clear();
  inside_boxes_.clear();
  const auto cluster_votes = static_cast<double>(total_votes(cells));
  for (std::size_t i = 0; i < known_.size(); ++i) {
    const Detection d = predicted(known_[i]);
    const double w = std::min(d.x_max_px, x_max + config_.margin_px) -
                     std::max(d.x_min_px, x_min - config_.margin_px);
    const double h = std::min(d.y_max_px, y_max + config_.margin_px) -
                     std::max(d.y_min_px, y_min - config_.margin_px);
    const double area = (d.x_max_px - d.x_min_px) * (d.y_max_px - d.y_min_px);
    // A hidden drone's votes are those it had when last seen: the cluster it is in now may be
    // several drones' (a share of their votes says nothing of it).
    const bool hidden = known_[i].hidden_since_us >= 0;
    if (w > 0.0 && h > 0.0 && w * h >= kLastInside * area &&
        (hidden || d.votes >= kLastMinShare * cluster_votes) && known_[i].age >= kLastMinAge &&
        about_square(d)) {
      inside_.push_back(i);
      inside_boxes_.push_back(d);
    }
  }
  // One drone mostly under or over a larger one: which cells are whose is a guess that would go
  // on from window to window. The larger one takes the cells; the smaller keeps a box of its
  // own where it is much smaller (below), else the tracker parts them by their sizes.
  under_.assign(inside_.size(), kNotUnder);
  for (std::size_t i = 0; i < inside_.size(); ++i)
    for (std::size_t k = i + 1; k < inside_.size(); ++k) {
      const ImageBox a = image_box(inside_boxes_[i]);
      const ImageBox b = image_box(inside_boxes_[k]);
      const double shared = intersection_area_px2(a, b);
      if (shared > 0.0 && shared >= kStackedShare * std::min(a.area_px2(), b.area_px2())) {
        // The smaller is under; under one of about its size whose box is not its own (two known
        // boxes of one drone are about one box), it keeps a box too.
        const std::size_t smaller = a.area_px2() < b.area_px2() ? i : k;
        under_[smaller] = kUnderLarger;
        const double larger_area = std::max(a.area_px2(), b.area_px2());
        if (std::min(a.area_px2(), b.area_px2()) > kKeptMaxShare * larger_area &&
            intersection_over_union(a, b) < kDistinctIou)
          under_[smaller] = kUnderSameSize;
      }
    }
  const std::size_t first_box = detections_.size();
  const auto parting =
      static_cast<std::size_t>(std::count(under_.begin(), under_.end(), kNotUnder));
  if (parting < 2) {
    emit(cells, 0);
  } else {
    part_among_known(cells, x_min, y_min, x_max, y_max);
  }
  // A drone hidden under or over a much larger one keeps its box, moved at its last speed.
  const std::size_t last_box = detections_.size();
  for (std::size_t k = 0; k < inside_.size(); ++k) {
    if (under_[k] == kNotUnder || config_.keep_hidden_us <= 0) continue;
    const KnownDrone& drone = known_[inside_[k]];
    if (drone.hidden_since_us >= 0 &&
        window_end_us_ - drone.hidden_since_us > config_.keep_hidden_us)
      continue;
    const ImageBox box = image_box(inside_boxes_[k]);
    const bool under_larger = std::any_of(
        detections_.begin() + static_cast<std::ptrdiff_t>(first_box),
        detections_.begin() + static_cast<std::ptrdiff_t>(last_box), [&](const Detection& d) {
          const ImageBox other = image_box(d);
          return intersection_area_px2(box, other) >= kLastInside * box.area_px2() &&
                 (under_[k] == kUnderSameSize ||
                  box.area_px2() <= kKeptMaxShare * other.area_px2());
        });
    if (!under_larger) continue;
    Detection kept = inside_boxes_[k];
    kept.t_us = window_end_us_;
    kept.x_min_px = std::max(0.0, kept.x_min_px);
    kept.y_min_px = std::max(0.0, kept.y_min_px);
    kept.x_max_px = std::min<double>(config_.sensor.width, kept.x_max_px);
    kept.y_max_px = std::min<double>(config_.sensor.height, kept.y_max_px);
    if (kept.x_max_px - kept.x_min_px < 1.0 || kept.y_max_px - kept.y_min_px < 1.0) continue;
    const bool repeats =
        std::any_of(detections_.begin(), detections_.end(), [&](const Detection& d) {
          return intersection_over_union(image_box(d), image_box(kept)) > kRepeatIou;
        });
    if (repeats) continue;
    {
      // One drone coming out from under another: the cluster's box is both, longer than wide;
      // the other drone is the square at its end away from this one.
      auto cover = detections_.begin() + static_cast<std::ptrdiff_t>(first_box);
      for (auto d = cover; d != detections_.begin() + static_cast<std::ptrdiff_t>(last_box); ++d)
        if (intersection_area_px2(box, image_box(*d)) >
            intersection_area_px2(box, image_box(*cover)))
          cover = d;
      square_at_far_end(*cover, kept, kEmergingAspect);
    }
    detections_.push_back(kept);
    kept_from_.push_back(static_cast<std::int32_t>(inside_[k]));
  }
}

void RotorDetector::part_among_known(std::span<std::size_t> cells, double x_min, double y_min,
                                     double x_max, double y_max) {
  const double cell = config_.cell_px;
  // The cluster's box as emit() would draw it.
  const double cluster_x_min = std::max(0.0, x_min - config_.margin_px);
  const double cluster_y_min = std::max(0.0, y_min - config_.margin_px);
  const double cluster_x_max = std::min<double>(config_.sensor.width, x_max + config_.margin_px);
  const double cluster_y_max = std::min<double>(config_.sensor.height, y_max + config_.margin_px);
  // Nearest in units of each box's size, so that a small drone beside a large one keeps its
  // own cells. The size is the box's shorter side: a box smeared along its drone's path (it took
  // a neighbour's edge cells) would otherwise reach farther each window and go on stretching.
  const auto owner = [&](std::size_t c) {
    const double x = (cell_column(c) + 0.5) * cell;
    const double y = (cell_row(c) + 0.5) * cell;
    std::size_t best = 0;
    double best_distance = 1e300;
    for (std::size_t k = 0; k < inside_.size(); ++k) {
      if (under_[k] != kNotUnder) continue;
      const Detection& d = inside_boxes_[k];
      const double size = std::min(d.x_max_px - d.x_min_px, d.y_max_px - d.y_min_px);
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
    // No further cut (the split is the known drones'); the part's box keeps the known box's
    // size and sits on the cluster's outer edges where the part reaches them: where two drones
    // overlap, which cells are whose is a guess.
    const std::size_t before = detections_.size();
    emit(cells.subspan(i, j - i), 3);
    if (detections_.size() > before) {
      Detection& part = detections_.back();
      const Detection& last = inside_boxes_[k];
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
  for (const std::size_t c : cells) {
    column_min = std::min(column_min, cell_column(c));
    column_max = std::max(column_max, cell_column(c));
    row_min = std::min(row_min, cell_row(c));
    row_max = std::max(row_max, cell_row(c));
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
      profile_[static_cast<std::size_t>((along_columns ? cell_column(c) : cell_row(c)) - low)] +=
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
        return (along_columns ? cell_column(c) : cell_row(c)) - low < cut;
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
          const int along = along_columns ? cell_column(c) : cell_row(c);
          const int across = along_columns ? cell_row(c) : cell_column(c);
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
  // Votes per 20 ms, so that a threshold on the score means the same for any window.
  const double score =
      1.0 - std::exp(-static_cast<double>(votes) * 20000.0 /
                     (static_cast<double>(config_.window_us) * config_.score_votes));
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
      late_column_min = std::min(late_column_min, cell_column(c));
      late_column_max = std::max(late_column_max, cell_column(c));
      late_row_min = std::min(late_row_min, cell_row(c));
      late_row_max = std::max(late_row_max, cell_row(c));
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
  kept_from_.push_back(-1);
}

}  // namespace evmocap::detect
