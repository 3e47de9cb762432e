#pragma once

/// @file
/// The training-free detector: propellers chop the light at their blade-pass rate (blades x
/// revolutions per second, about 100-1000 Hz for small quadrotors), which no floor, shadow or
/// moving edge has. Per pixel, each rise (an OFF event followed by an ON one) gives the period
/// since the pixel's last rise; a period in the blade-pass band that repeats the one before it
/// (within a tolerance) is a vote for a rotor at that pixel. Votes are summed over cells of a
/// few pixels; per window, the cells with enough votes that lie within a small gap of each other
/// are one drone (its rotor discs about touch), a cluster much longer than wide is cut in two at
/// its valley of votes (two drones side by side), and each drone is one box. A cluster that holds
/// two or more drones known from earlier windows, each about square and a box of its own for
/// 0.2 s (drones that now touch in the image, one flying under or beside another), is parted
/// among them; one hidden under a much larger one, or under one of about its size in another
/// place, may keep its box (keep_hidden_us), and the cluster's box then becomes the other's.

#include <climits>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/core/image_box.hpp>
#include <evmocap/detect/blade_pass.hpp>
#include <span>
#include <utility>
#include <vector>

namespace evmocap::detect {

/// @brief A box a detector stands by, in pixels (x right, y down; the max edges exclusive).
struct Detection {
  std::int64_t t_us{0};  ///< the end of its window: the time the box describes
  double x_min_px{0.0};
  double y_min_px{0.0};
  double x_max_px{0.0};
  double y_max_px{0.0};
  double score{0.0};       ///< in (0, 1]
  std::uint32_t votes{0};  ///< rotor detector: repeated blade-pass periods inside the box
};

[[nodiscard]] inline ImageBox image_box(const Detection& d) {
  return {d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px};
}

struct RotorDetectorConfig {
  SensorGeometry sensor{};
  std::int64_t window_us{20000};
  double min_blade_pass_hz{80.0};
  double max_blade_pass_hz{2000.0};
  double period_tolerance{0.25};  ///< a period this close (relative) to the one before repeats it
  int cell_px{4};
  /// A cell with fewer votes in a 20 ms window (scaled with the window) has no rotor.
  double min_cell_votes_per_20ms{4.0};
  /// Rotor cells with at most this gap between them are one drone's (a quadrotor's rotor discs
  /// touch or lie a little apart; two drones seldom come this near in the image).
  double merge_gap_px{12.0};
  int min_cells{2};       ///< fewer rotor cells than this make no box
  double margin_px{1.0};  ///< the box grows by this, for the blade tips' rim
  /// Score = 1 - exp(-votes per 20 ms / score_votes): a Tello-class drone 2 m away gives
  /// 5,000-25,000 votes in 20 ms (a score of 0.99 and more); 357 votes give 0.3.
  double score_votes{1000.0};
  /// Lower-scoring boxes are dropped: most are a drone's blinking LEDs where its blades are
  /// about as bright as the floor (four small boxes at its rotor hubs, 114-400 votes), or a
  /// part of a drone's rotors. On the randomised scenes 0.3 took precision from 0.59 to 0.68
  /// (held-out) and 0.48 to 0.65 (validation) at the same recall; the arenas and the second
  /// generator lost no box.
  double min_score{0.3};
  /// The box from the cells a rotor still swept in the window's second half (where there are
  /// any), not smeared back along a moving drone's path. Off by default: on arena-6 it raises
  /// recall (4 s: 0.917 to 0.936) but its tighter boxes of two drones parting diagonally from
  /// one box cost the Kalman tracker identities over 10 s (5 switches against none).
  bool box_from_late_half{false};
  /// A drone that had a box of its own for 0.2 s and is then hidden under or over another (a
  /// much larger one, or one of about its size whose box is not the same; its rotors inside the
  /// other's cluster) keeps a box, moved at its last speed, for this long while that cluster
  /// still covers it; 0 turns this off.
  std::int64_t keep_hidden_us{1'000'000};
};

/// @brief The rotor-frequency detector, window by window over a time-ordered stream.
///
/// Allocation-free per event: BladePassPixels' three flat per-pixel arrays and one per-cell
/// counter. Windows
/// without events make no call (a gap in the stream skips straight over them).
class RotorDetector {
 public:
  /// @throws ConfigError for a sensor without a size or settings out of range.
  explicit RotorDetector(RotorDetectorConfig config);

  /// Adds events in time order; calls `on_window(t_end_us, std::span<const Detection>, events)`
  /// for each window the events complete.
  template <class OnWindow>
  void push(EventSpan events, OnWindow&& on_window) {
    for (const Event& e : events) {
      if (e.t_us >= window_end_us_) [[unlikely]] {
        if (!started_) {
          start(e.t_us);
        } else {
          end_windows(e.t_us, on_window);
        }
      }
      if (e.x >= config_.sensor.width || e.y >= config_.sensor.height) [[unlikely]] {
        ++off_sensor_;
        continue;
      }
      const std::size_t pixel = static_cast<std::size_t>(e.y) * config_.sensor.width + e.x;
      ++window_events_;
      if (blade_pass_.step(pixel, e.t_us, e.polarity).vote) {
        const std::size_t cell = cell_of_pixel(e.x, e.y);
        ++votes_[cell];
        late_votes_[cell] += static_cast<std::uint32_t>(e.t_us >= late_from_us_);
        // A rotor sweeps every pixel of its cell; a hot pixel blinks alone.
        const auto voter = static_cast<std::uint32_t>(pixel);
        if (voter_[cell] != voter) voter_[cell] = voter_[cell] == kNoVoter ? voter : kManyVoters;
      }
    }
  }

  /// Ends the stream: the window holding the last events is closed.
  template <class OnWindow>
  void flush(OnWindow&& on_window) {
    if (started_ && window_events_ > 0) end_windows(window_end_us_, on_window);
  }

  [[nodiscard]] const RotorDetectorConfig& config() const { return config_; }
  [[nodiscard]] std::uint64_t off_sensor_events() const { return off_sensor_; }
  /// The last window's vote per cell (cells of cell_px, row-major), for pictures and tests.
  [[nodiscard]] std::span<const std::uint32_t> last_votes() const { return shown_votes_; }
  [[nodiscard]] int cell_columns() const { return cell_columns_; }
  [[nodiscard]] int cell_rows() const { return cell_rows_; }

 private:
  [[nodiscard]] int cell_column(std::size_t cell) const {
    return static_cast<int>(cell % static_cast<std::size_t>(cell_columns_));
  }
  [[nodiscard]] int cell_row(std::size_t cell) const {
    return static_cast<int>(cell / static_cast<std::size_t>(cell_columns_));
  }
  [[nodiscard]] std::size_t cell_of_pixel(std::uint16_t x, std::uint16_t y) const {
    return static_cast<std::size_t>(cell_row_of_y_[y]) + cell_column_of_x_[x];
  }
  void start(std::int64_t t_us);
  /// Closes the open window (its boxes into detections_), then moves to the window holding
  /// `t_us`, skipping empty ones.
  void close_window();

  template <class OnWindow>
  void end_windows(std::int64_t t_us, OnWindow&& on_window) {
    const std::int64_t end_us = window_end_us_;
    const std::size_t events = window_events_;
    close_window();
    if (events > 0) on_window(end_us, std::span<const Detection>(detections_), events);
    move_to(t_us);
  }
  void move_to(std::int64_t t_us);

  RotorDetectorConfig config_;
  BladePassPixels blade_pass_;
  std::uint32_t min_cell_votes_{1};
  int cell_columns_{0};
  int cell_rows_{0};
  std::vector<std::uint32_t> cell_column_of_x_;
  std::vector<std::uint32_t> cell_row_of_y_;  // cell row x cell columns
  std::vector<std::uint32_t> votes_;          // per cell, this window
  std::vector<std::uint32_t> late_votes_;     // per cell, this window's second half
  std::int64_t late_from_us_{0};
  static constexpr std::uint32_t kNoVoter = UINT32_MAX;
  static constexpr std::uint32_t kManyVoters = UINT32_MAX - 1;
  std::vector<std::uint32_t> voter_;  // per cell, this window: its one voting pixel, or none, many
  std::vector<std::uint32_t> shown_votes_;  // per cell, the last window closed
  std::vector<std::int32_t> labels_;        // per cell, clustering scratch
  std::vector<std::size_t> stack_;
  /// A cluster's rotor cells, split among the known drones that lie in it when there are
  /// two or more (drones apart then, touching now), each part to emit().
  void split_by_last_window(std::span<std::size_t> cells);
  /// The cells of a cluster spanning [x_min, x_max) x [y_min, y_max) px, parted among the known
  /// drones in it (inside_, but for those under_ a larger one), one box each.
  void part_among_known(std::span<std::size_t> cells, double x_min, double y_min, double x_max,
                        double y_max);
  std::vector<Detection> inside_boxes_;  // per entry of inside_: its known drone's box now
  [[nodiscard]] std::uint64_t total_votes(std::span<const std::size_t> cells) const;
  /// One box from `cells` (a cluster's rotor cells), or two if it is two drones side by side.
  void emit(std::span<std::size_t> cells, int depth);
  /// A drone the detector knows from earlier windows: its last box of its own (at box.t_us),
  /// or a box it keeps for it while it is hidden under or over another.
  struct KnownDrone {
    Detection box;
    std::uint32_t age{1};  ///< windows it has been a box of its own
    double vx_px_s{0.0};
    double vy_px_s{0.0};
    std::int64_t hidden_since_us{-1};  ///< the first window end it was not seen in; -1: seen
  };
  /// Its box at the open window's end: as last seen, or moved at its speed while hidden.
  [[nodiscard]] Detection predicted(const KnownDrone& drone) const;
  /// Each box of the window closed now takes the known drone it continues (or was kept for);
  /// known drones without one that a box still covers are kept as hidden.
  void update_known_drones();
  std::vector<KnownDrone> known_;  // as of the window closed last
  std::vector<KnownDrone> next_known_;
  std::vector<std::int32_t> kept_from_;  // per box of this window: the known drone it keeps, or -1
  std::vector<char> succeeded_;          // per known drone: a box of this window continues it
  /// Per entry of inside_: whether it is mostly under or over another drone of the cluster.
  enum Under : char { kNotUnder = 0, kUnderLarger = 1, kUnderSameSize = 2 };
  std::vector<char> under_;  // Under: a much larger drone, or one of about its size elsewhere
  std::vector<std::size_t> inside_;
  std::vector<std::size_t> members_;  // clusters' cells, one cluster after the other
  std::vector<std::pair<std::size_t, std::size_t>> clusters_;  // [first, last) into members_
  std::vector<double> profile_;
  std::vector<Detection> detections_;
  std::size_t window_events_{0};
  std::int64_t window_end_us_{0};
  bool started_{false};
  std::uint64_t off_sensor_{0};
};

}  // namespace evmocap::detect
