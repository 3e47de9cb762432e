#pragma once

/// @file
/// @brief What a real LED tracker does to its observations, as measured on the thesis' flight
/// logs (a 2013 DVS128 tracker's per-LED pixel tracks): white noise and a slowly varying bias,
/// values repeated stale from the row before, labels swapped between LEDs, jumps of a few pixels
/// and of tens of pixels (to a reflection), LEDs missing, and after a long gap all of them wrong
/// for a few rows. Applied to clean observations (the simulator's `gt/leds.csv`, or a
/// TrackerFlight), it gives the pose stage data as messy as a real tracker's.

#include <cstdint>
#include <evmocap/core/marker_model.hpp>
#include <span>
#include <string_view>
#include <vector>

namespace evmocap::sim {

/// @brief The fault figures; the defaults are those measured on the thesis' real logs.
struct TrackerFaultsConfig {
  double white_sigma_px{0.6};       ///< white noise, per axis
  double bias_sigma_px{0.5};        ///< slowly varying bias, per axis (about 0.7 px in all)
  double bias_correlation_s{1.5};   ///< the bias' correlation time
  double stale_share{0.058};        ///< observations that repeat the row before's value exactly
  int max_stale_rows{16};           ///< a stale run lasts 1 to this many rows
  double swap_share{0.005};         ///< observations whose label belongs to another LED
  double diagonal_swap_share{0.2};  ///< of the swaps, those of two diagonal LEDs (mirrors)
  int max_swap_rows{6};             ///< a swap lasts 1 to this many rows
  double jump_share{0.019};         ///< observations 3 to 5 px off
  double big_jump_rate_per_led_s{0.09};  ///< jumps of 10 px or more (median 32 px, 4 rows)
  double missing_led_row_share{0.04};    ///< rows with one LED fewer than the geometry shows
  double gap_rate_per_s{0.3};  ///< whole-body gaps (50 ms to 20 s) on top of the geometry's
  /// After a gap this long (a flip, the body out of view), all LEDs are wrong for 1 to 5 rows
  /// with this probability.
  double relock_gap_s{0.15};
  double relock_wrong_probability{0.5};
  double width_px{128.0};  ///< a tracker reports positions on its sensor only
  double height_px{128.0};
};

/// @brief What was done to one observation (the truth a test scores fault detection by).
enum class ObservationFault : std::uint8_t {
  kNone,     ///< only noise and bias
  kStale,    ///< the value of the row before, repeated
  kSwapped,  ///< another LED's position under this one's label
  kJump,     ///< 3 to 5 px off
  kBigJump,  ///< 10 px or more off (a reflection)
  kRelock,   ///< wrong after a gap, with the others
};

/// @return "none", "stale", "swapped", "jump", "big_jump" or "relock".
[[nodiscard]] std::string_view to_string(ObservationFault fault);

struct FaultyObservation {
  MarkerObservation observation;
  ObservationFault fault{ObservationFault::kNone};
};

/// @brief Applies a real tracker's faults to clean observations. A row is the observations of
/// one body at one time; the input must be in time order. Deterministic for a seed.
/// @throws ConfigError on a bad setting or observations out of time order.
[[nodiscard]] std::vector<FaultyObservation> apply_tracker_faults(
    std::span<const MarkerObservation> clean, const MarkerModel& model,
    const TrackerFaultsConfig& config, std::uint64_t seed);

}  // namespace evmocap::sim
