#pragma once

/// @file
/// Boxes for drones hidden under or over another, for a detector that sees whole boxes only
/// (the CNN): one drone flying under another gives one box for both, and the one below loses its
/// box until it comes out. A drone that had a box of its own for a while and has none now, but
/// lies inside another's box, keeps its box, moved at its last speed, for up to keep_hidden_us;
/// a covering box much longer than wide (the two drones coming apart) becomes the square at its
/// end away from the kept one. The rotor detector does the same on its rotor cells, where it can
/// also part a cluster among the drones in it.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/detect/rotor_detector.hpp>
#include <vector>

namespace evmocap::detect {

/// @brief Two drones coming apart, one kept hidden: `cover`, their one box, if at least
/// `min_aspect` times longer than wide, becomes the other's square, at its end away from `kept`.
/// @return whether it did.
bool square_at_far_end(Detection& cover, const Detection& kept, double min_aspect);

/// @return whether `d` is about square, as one drone's box is (not two drones', nor a piece).
[[nodiscard]] bool about_square(const Detection& d);

/// @brief Moves a known drone's smoothed speed towards what its box `now` and its box `before`
/// show, where both are of about one size (not a box two drones make).
void follow_box_speed(const Detection& before, const Detection& now, double& vx_px_s,
                      double& vy_px_s);

struct HiddenDronesConfig {
  SensorGeometry sensor{};
  std::int64_t keep_hidden_us{1'000'000};  ///< 0: no box is kept
};

class HiddenDrones {
 public:
  /// @throws ConfigError for a negative keep_hidden_us or a sensor without a size.
  explicit HiddenDrones(HiddenDronesConfig config);

  /// @brief Takes one window's boxes (at `window_end_us`, after the detector's own rules) and
  /// appends the boxes it keeps for hidden drones; trims the boxes that cover them.
  void update(std::int64_t window_end_us, std::vector<Detection>& boxes);

  /// Boxes kept so far (for summaries and tests).
  [[nodiscard]] std::uint64_t kept_boxes() const { return kept_boxes_; }

 private:
  struct KnownDrone {
    Detection box;         ///< its last box of its own
    std::uint32_t age{1};  ///< windows it has been a box of its own
    double vx_px_s{0.0};   ///< its speed, smoothed over boxes of about one size
    double vy_px_s{0.0};
    double width_px{0.0};  ///< its size from boxes touching no other (blended boxes are larger)
    double height_px{0.0};
    std::int64_t hidden_since_us{-1};  ///< the first window end it was not seen in; -1: seen
  };
  [[nodiscard]] Detection predicted(const KnownDrone& drone, std::int64_t t_us) const;

  HiddenDronesConfig config_;
  std::vector<KnownDrone> known_;
  std::vector<KnownDrone> next_known_;
  std::vector<Detection> at_now_;        // per known drone: its box at this window's end
  std::vector<std::int32_t> continues_;  // per box: the known drone it continues, or -1
  std::vector<char> succeeded_;          // per known drone: a box continues it
  std::uint64_t kept_boxes_{0};
};

}  // namespace evmocap::detect
