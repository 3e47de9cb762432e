#pragma once

/// @file
/// @brief Multi-object trackers over a detector's boxes: one call per window, the tracks it
/// stands by back. Two trackers share the interface: IDTrack, the paper's k-d-tree
/// nearest-neighbour rule (the reference), and KalmanTracker, which keeps identities through
/// crossings, occlusions, hovering and ghosts (see kalman_tracker.hpp).

#include <cstdint>
#include <evmocap/core/image_box.hpp>
#include <span>
#include <string_view>

namespace evmocap::mot {

enum class TrackState : std::uint8_t {
  kTentative,  ///< seen, not yet believed (never reported)
  kConfirmed,  ///< matched a detection in this window
  kCoasting,   ///< believed, not detected in this window: the box is its prediction
};

[[nodiscard]] constexpr std::string_view to_string(TrackState state) {
  switch (state) {
    case TrackState::kTentative:
      return "tentative";
    case TrackState::kConfirmed:
      return "confirmed";
    default:
      return "coasting";
  }
}

/// @brief A track a tracker reports at a window's time.
struct Track {
  std::int64_t id{0};
  ImageBox box;
  double score{0.0};  ///< the last detection's it matched
  TrackState state{TrackState::kConfirmed};
  double vx_px_per_s{0.0};
  double vy_px_per_s{0.0};
  std::int64_t last_detected_us{0};
};

/// @brief A window a track was tentative in, reported once the track is confirmed.
struct PastTrack {
  std::int64_t t_us{0};
  Track track;
};

class MultiTracker {
 public:
  virtual ~MultiTracker() = default;
  /// Takes one window's detections (the boxes of time `t_us`, later than the last call's) and
  /// returns the tracks it reports at `t_us`, valid until the next call.
  /// @throws ConfigError for a time before the last call's.
  virtual std::span<const Track> update(std::int64_t t_us,
                                        std::span<const ScoredBox> detections) = 0;
  /// The windows that the tracks confirmed in the last update() were detected in while they
  /// were tentative, oldest first and none older than the tracker's history span before that
  /// update (for offline use: a live tracker cannot report the past); empty for a tracker that
  /// does not keep them. Valid until the next call.
  [[nodiscard]] virtual std::span<const PastTrack> confirmed_history() const { return {}; }
  [[nodiscard]] virtual std::string_view name() const = 0;
  /// Identities given so far.
  [[nodiscard]] virtual std::int64_t identities() const = 0;
};

}  // namespace evmocap::mot
