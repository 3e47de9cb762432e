#pragma once

/// @file
/// @brief Observations that come LED by LED, each at its own time (a tracker that reports an
/// LED whenever it has measured it, or LEDs slower than its window), gathered per body: at
/// each time, the newest observation of every LED of the body within a horizon. PnP then has
/// enough LEDs to start, and BodyTracker fuses each observation once, at its own age.

#include <cstdint>
#include <evmocap/core/marker_model.hpp>
#include <span>
#include <vector>

namespace evmocap::pose {

class HeldObservations {
 public:
  /// @throws ConfigError when hold_s is negative.
  HeldObservations(const MarkerModel& model, double hold_s);

  /// @brief The observations of `body` in `group` (one time), then the newest earlier one of
  /// each of its other LEDs seen at most hold_s before; remembers the group's. The span is
  /// valid until the next call.
  std::span<const MarkerObservation> gather(std::size_t body,
                                            std::span<const MarkerObservation> group);

 private:
  struct Body {
    std::vector<int> ids;                   // of its LEDs
    std::vector<MarkerObservation> newest;  // per LED; t_us < 0: none yet
    std::vector<char> in_group;             // per LED, scratch
  };
  std::vector<Body> bodies_;
  std::int64_t hold_us_;
  std::vector<MarkerObservation> gathered_;
};

}  // namespace evmocap::pose
