#pragma once

/// @file
/// @brief The tracker that fixes IDTrack's failures.
/// - Per track a constant-velocity Kalman filter on the box centre, with its width and height
///   as slowly varying states; a detection is gated by its Mahalanobis distance.
/// - Detections go to tracks by optimal assignment (the Hungarian method), believed tracks
///   first, then tentative ones.
/// - Life cycle: a new track is tentative until `confirm_hits` detections; a believed track not
///   detected coasts on its prediction (its speed kept for a crossing, then decaying) and is
///   still reported for `coast_us` (a track in a box it shares with another drone is seen, not
///   coasting), and not beyond the image's edges; it is kept for re-identification until
///   `forget_us`.
/// - Drones seen as one box (one passing under another, or side by side): a box that gates a
///   track and holds others (gated and smaller than it, or mostly inside it), or that no track
///   took and holds most of two or more tracks' boxes, gives each drone its outer edges. Tracks
///   that share one box for `one_drone_after_us` are one drone. A track found to hold two or
///   more smaller boxes (born of drones seen as one) restarts on the box nearest its centre.
/// - No new track from a detection that overlaps a track seen in the window, and none confirmed
///   that only copies another track's motion with a weaker score (its shadow, or its reflection
///   on the floor).

#include <Eigen/Core>
#include <array>
#include <evmocap/core/event.hpp>
#include <evmocap/mot/tracker.hpp>
#include <vector>

namespace evmocap::mot {

/// Offline (tracking a file), the span of a tentative track's detections to keep and report
/// once it is confirmed (KalmanTrackerConfig::history_us): a track's rows then start at its
/// first detection.
inline constexpr std::int64_t kOfflineHistory_us = 500000;

struct KalmanTrackerConfig {
  double acceleration_px_per_s2{2500.0};  ///< process noise: white acceleration, one sigma
  double size_rate_px_per_s{40.0};        ///< process noise of the width and height
  /// A detection's centre error, one sigma: this fraction of its size, at least 1 px.
  double centre_sigma_fraction{0.06};
  double size_sigma_fraction{0.25};  ///< a detection's width and height error, one sigma
  double gate_chi2{18.47};           ///< squared Mahalanobis gate (99.9 % for 4 degrees)
  /// While coasting, a track's position sigma stops growing at this many box sizes.
  double max_position_sigma_boxes{1.0};
  /// A coasting track keeps its speed this long (a drone passing under another), then its
  /// speed halves every `coast_speed_half_life_s`.
  std::int64_t coast_keep_speed_us{400000};
  double coast_speed_half_life_s{0.25};
  int confirm_hits{3};                       ///< detections that make a track believed
  std::int64_t tentative_timeout_us{60000};  ///< a tentative track missed this long is dropped
  /// A tentative track's detections over this span are kept and, once it is confirmed, given
  /// back by confirmed_history() (offline, a track then starts at its first detection, not its
  /// confirmation); 0 keeps none, as live.
  std::int64_t history_us{0};
  /// A believed track seen neither on a box of its own nor in one it shares is reported this long.
  std::int64_t coast_us{500000};
  std::int64_t forget_us{3000000};  ///< and kept to be found again this long
  double min_birth_score{0.2};      ///< a weaker detection starts no track
  /// A detection overlapping a believed track's box by at least this IoU starts no track.
  double birth_overlap_iou{0.05};
  /// A box that holds this much of each of two or more believed tracks' boxes (one of them its
  /// own, or all left without a box) is those drones seen as one.
  double merged_inside_fraction{0.6};
  /// Tracks that share one box for this long are one drone the detector once saw in pieces
  /// (drones crossing share one for less): the one whose size fits the box best keeps its id
  /// (the oldest among equals), the others are set aside to be found again. Tracks that have each
  /// been about the shared box's size while sharing it (at least `whole_share` of its width and
  /// height: drones, one over the other, not pieces of one) are joined only after
  /// `stacked_one_drone_after_us`.
  std::int64_t one_drone_after_us{600000};
  double whole_share{0.7};
  std::int64_t stacked_one_drone_after_us{2400000};
  /// Tracks that each had a box of their own in fewer than `young_windows` windows before they
  /// shared one are pieces of a drone the detector first saw in pieces (drones that cross were
  /// seen apart for longer): joined after `young_one_drone_after_us`. 0: off.
  int young_windows{10};
  std::int64_t young_one_drone_after_us{100000};
  /// Ghosts: a candidate born within this many box sizes of another track (its parent), with a
  /// weaker mean score, that has moved with it over its last 12 windows (displacements within
  /// `ghost_angle_deg`, length ratio 0.2-1.5) or that both have stayed within `still_px`, is
  /// not confirmed.
  double ghost_radius_boxes{4.0};
  double ghost_angle_deg{25.0};
  double still_px{4.0};
  /// The image's size, when known (0 where not): a coasting track less than `min_in_view` of
  /// whose box lies on the image has left the view and is not reported (it is kept to be found
  /// again as any coasting track), and reported boxes are clipped to the image. Without a size,
  /// only the image's left and top edges (0) are known.
  SensorGeometry sensor{};
  double min_in_view{0.5};
};

class KalmanTracker final : public MultiTracker {
 public:
  /// @throws ConfigError for a setting out of range.
  explicit KalmanTracker(KalmanTrackerConfig config = {});
  std::span<const Track> update(std::int64_t t_us, std::span<const ScoredBox> detections) override;
  [[nodiscard]] std::span<const PastTrack> confirmed_history() const override {
    return confirmed_history_;
  }
  [[nodiscard]] std::string_view name() const override { return "kalman"; }
  [[nodiscard]] std::int64_t identities() const override { return next_id_ - 1; }
  /// Candidates held back as another track's ghost so far (window by window).
  [[nodiscard]] std::uint64_t ghost_windows() const { return ghost_windows_; }
  /// Boxes taken as several drones' at once so far.
  [[nodiscard]] std::uint64_t merged_boxes() const { return merged_windows_; }
  /// Tracks found to be several drones and restarted on one of them so far.
  [[nodiscard]] std::uint64_t split_tracks() const { return split_tracks_; }
  /// Groups of tracks found to be one drone (sharing one box for `one_drone_after_us`) so far.
  [[nodiscard]] std::uint64_t joined_tracks() const { return joined_tracks_; }
  /// Tracks set aside when joined that came out of the shared box again, so far.
  [[nodiscard]] std::uint64_t found_set_aside() const { return found_set_aside_; }

 private:
  using State = Eigen::Matrix<double, 6, 1>;  // cx, cy, vx, vy, w, h
  using Covariance = Eigen::Matrix<double, 6, 6>;
  struct Filter {
    std::int64_t id{0};  // 0 while tentative
    State x;
    Covariance p;
    int hits{0};
    int own_windows{0};                // on a box of its own, ever (hits may be reset)
    std::int64_t last_detected_us{0};  // on a box of its own
    std::int64_t last_seen_us{0};      // on its own box or one it shared with other drones
    std::int64_t shared_since_us{-1};  // sharing boxes since, -1 while on its own
    bool stacked{false};    // while sharing, it has been about the shared box's size: a drone
    bool set_aside{false};  // joined into another, kept to be found again if it comes out
    double score{0.0};
    double score_sum{0.0};
    bool believed{false};
    bool detected{false};
    std::uint64_t key{0};         // unique, for tracks tentative or believed
    std::uint64_t parent_key{0};  // the track it was born beside, for the ghost test
    // Its centre and its parent's over its last windows (a ring), for the ghost test.
    struct TrailPoint {
      double x_px{0.0};
      double y_px{0.0};
      double parent_x_px{0.0};
      double parent_y_px{0.0};
    };
    std::vector<PastTrack> history;  // while tentative, its windows detected (history_us)
    std::array<TrailPoint, 12> trail{};
    std::size_t trail_next{0};
    std::size_t trail_size{0};
  };

  void predict(Filter& filter, double dt_s) const;
  /// A detection's covariance (centre x, y, width, height) for its measurement `z`.
  [[nodiscard]] Eigen::Matrix4d measurement_noise(const Eigen::Vector4d& z) const;
  void correct(Filter& filter, const ScoredBox& detection, std::int64_t t_us);
  /// Corrects tracks from one box that holds them all: each axis along which the box is longer
  /// than one drone gives the first drone its low edge and the last its high edge (those between
  /// lie inside); along an axis it is about one drone long, all lie near its middle.
  void correct_merged(const std::vector<Filter*>& group, const ScoredBox& detection,
                      std::int64_t t_us);
  void take_merged_boxes(std::span<const ScoredBox> detections, std::vector<char>& detection_taken,
                         std::int64_t t_us);
  /// A would-be birth that is a set-aside track coming out again: that track, restarted.
  bool find_set_aside(const ScoredBox& detection, std::int64_t t_us);
  void take_split_boxes(std::span<const ScoredBox> detections, std::vector<char>& detection_taken,
                        std::int64_t t_us);
  /// Whether `fraction` of `inner`'s area lies inside `outer`.
  [[nodiscard]] static bool within(const ImageBox& inner, const ImageBox& outer, double fraction);
  /// Whether `merged_inside_fraction` of `inner` lies inside `outer`.
  [[nodiscard]] bool mostly_inside(const ImageBox& inner, const ImageBox& outer) const;
  /// The part of a box on the image (as far as its size is known).
  [[nodiscard]] ImageBox in_view(const ImageBox& box) const;
  /// Less than `min_in_view` of it on the image: a drone that has left the view, which is
  /// reported nowhere and joins no shared box.
  [[nodiscard]] bool off_image(const ImageBox& box) const;
  /// Touching an edge of the image, within a tenth of its size and 2 px (as far as the image's
  /// size is known).
  [[nodiscard]] bool at_image_edge(const ImageBox& box) const;
  /// Whether `inner` is smaller than `outer` and overlaps it.
  [[nodiscard]] static bool fits_in(const ImageBox& inner, const ImageBox& outer);
  /// (Re)starts a filter on one box: its centre and size, speed unknown.
  void start(Filter& filter, const ScoredBox& detection, std::int64_t t_us) const;
  /// One axis of a track's centre from a measurement `slack_px` vaguer than a detection's.
  void correct_position(Filter& filter, int axis, double centre_px, double size_px,
                        double slack_px) const;
  /// Squared Mahalanobis distance and the assignment cost of a detection for a track, or a
  /// negative distance when it lies outside the gate.
  [[nodiscard]] std::pair<double, double> gate(const Filter& filter, const ImageBox& box) const;
  void assign(const std::vector<std::size_t>& filters, std::span<const ScoredBox> detections,
              std::vector<char>& detection_taken, std::int64_t t_us);
  void part_by_size(const std::vector<std::size_t>& filters, const std::vector<std::size_t>& open,
                    std::span<const ScoredBox> detections, std::vector<int>& assigned) const;
  [[nodiscard]] bool is_ghost(const Filter& candidate) const;
  [[nodiscard]] static ImageBox box_of(const State& x);

  KalmanTrackerConfig config_;
  std::vector<Filter> filters_;
  std::vector<Track> reported_;
  std::vector<PastTrack> confirmed_history_;
  std::int64_t next_id_{1};
  std::int64_t last_t_us_{INT64_MIN};
  std::uint64_t next_key_{1};
  std::uint64_t ghost_windows_{0};
  std::uint64_t merged_windows_{0};
  std::uint64_t split_tracks_{0};
  std::uint64_t joined_tracks_{0};
  std::uint64_t found_set_aside_{0};
};

}  // namespace evmocap::mot
