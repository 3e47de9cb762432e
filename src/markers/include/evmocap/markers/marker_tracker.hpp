#pragma once

/// @file
/// @brief Steps five and six of the thesis pipeline, and the whole of it behind one interface:
/// one particle filter per LED (sub-pixel position, creation time, an uncertainty that grows
/// with the largest image speed, expiry, merging by uncertainty-weighted interpolation and a
/// product of Gaussians), then per body the best combination of particles at distinct
/// positions (product of weights, particles sorted by weight, branches bounded by the weakest
/// hypothesis kept).

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/core/marker_model.hpp>
#include <evmocap/markers/frequency_maps.hpp>
#include <evmocap/markers/timestamp_resolution.hpp>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace evmocap::markers {

/// @brief Settings of the particle filters and the combination search.
struct TrackerConfig {
  int particles_per_led{5};
  double candidate_sigma_px{2.0};     ///< uncertainty of a new candidate (thesis: 2 px)
  double max_image_speed_px_s{3000};  ///< how fast the uncertainty grows
  double expiry_sigma_px{8.0};        ///< a particle this uncertain is deleted
  double min_distinct_px{3.0};        ///< two LEDs of one combination are at least this apart
  int min_leds{3};                    ///< fewer visible LEDs: no observation of the body
  /// An LED whose period is longer than the window is missing from some windows: it is still
  /// reported until this many of its periods after its last candidate, with that candidate's
  /// time (so the pose filter knows its age). 0: only LEDs seen in the window.
  double hold_periods{1.0};
  int hypotheses{8};  ///< combinations kept during the search
  /// A particle weaker than this share of its LED's recent strongest is not reported: in a
  /// window an LED is missing from, the strongest of many noise pixels (hot pixels) in its map
  /// may still pass min_weight, anywhere in the image. LEDs with blink codes are exempt.
  double min_weight_share{0.1};
  double level_memory_us{50000.0};  ///< how fast an LED's recent strongest is forgotten
};

/// @brief Events in, marker observations out: the thesis pipeline for every body of a marker
/// model at once.
class MarkerTracker {
 public:
  struct Config {
    FrequencyMapConfig maps{};
    TrackerConfig tracker{};
    /// Estimate the stream's clock tick from its first 200 distinct timestamps
    /// (TimestampResolution); a tick coarser than maps.timestamp_resolution_us replaces it.
    bool detect_timestamp_resolution{true};
  };

  /// @throws ConfigError when the model has no LED, or two LEDs share a frequency.
  MarkerTracker(SensorGeometry geometry, MarkerModel model, Config config);

  /// @brief Feeds time-ordered events; calls on_observations(std::span<const MarkerObservation>)
  /// once per window with every body seen in it (bodies with fewer than min_leds LEDs are left
  /// out). Observations of LEDs seen in the window carry its newest event's time; held ones
  /// (see TrackerConfig::hold_periods) the time of the window they were last seen in.
  void add(EventSpan events,
           const std::function<void(std::span<const MarkerObservation>)>& on_observations);

  [[nodiscard]] const MarkerModel& model() const { return model_; }
  [[nodiscard]] std::uint64_t windows() const { return windows_; }
  /// The timestamp resolution the weighting allows for, us (see Config).
  [[nodiscard]] double timestamp_resolution_us() const {
    return maps_.config().timestamp_resolution_us;
  }
  /// The interval spread measured at the reported LEDs, us (FrequencyMaps::interval_spread_us).
  [[nodiscard]] double interval_spread_us() const { return maps_.interval_spread_us(); }
  /// The period tolerance's floor in use, us (FrequencyMaps::period_floor_us).
  [[nodiscard]] double period_floor_us() const { return maps_.period_floor_us(); }

 private:
  struct Particle {
    double u_px, v_px;  // filtered position
    double weight;
    double sigma_px;
    std::int64_t t_created_us;
    std::int64_t t_updated_us;
    double measured_u_px, measured_v_px;  // the last candidate merged into it
    bool fresh;                           // updated in the current window
    double score{0.0};                    // log(max(weight, 1)) + 1, for the search
  };
  struct Led {
    std::size_t body;
    int id;
    std::int64_t hold_us;  // beyond the window: see TrackerConfig::hold_periods
    bool coded;            // identified by a blink code, not a frequency
    std::vector<Particle> particles;
    bool seen{false};   // a particle of it seen before is fresh
    bool held{false};   // a particle of it not fresh is within the hold
    double level{0.0};  // its fresh particles' strongest weight lately (see min_weight_share)
  };
  /// Whether a particle is reported in the current window: seen in it, or held while its LED
  /// is not seen. A particle born in this window waits while its LED is held: in a window a
  /// slow LED is missing from, the strongest clutter of its map (a propeller's blade edges)
  /// would otherwise be taken for it.
  [[nodiscard]] bool reportable(const Led& led, const Particle& p) const {
    const bool born_now = p.t_created_us == p.t_updated_us;
    const bool in_window = p.fresh && (!born_now || !led.held || led.seen);
    const bool in_hold = !p.fresh && !led.seen && newest_us_ - p.t_updated_us <= led.hold_us;
    return (in_window || in_hold) && p.weight >= config_.tracker.min_weight_share * led.level;
  }

  void update(std::span<const Candidate> candidates);
  void combine(std::size_t body, std::int64_t t_us);
  void search(std::size_t depth, double score);

  MarkerModel model_;
  Config config_;
  FrequencyMaps maps_;
  TimestampResolution resolution_;
  std::vector<Led> leds_;                            // in target (frequency) order
  std::vector<std::vector<std::size_t>> body_leds_;  // per body: indices into leds_
  std::vector<MarkerObservation> out_;
  std::vector<FrequencyMaps::WatchedLed> watched_;  // the fresh LEDs of out_, by target
  std::uint64_t windows_{0};
  // Combination search state.
  std::vector<std::size_t> search_leds_;
  std::vector<double> bound_;
  std::vector<int> choice_;  // per LED of the body: its particle, -1: none
  // The best combinations found, best first: their scores, and their choices side by side.
  std::vector<double> best_scores_;
  std::vector<int> best_choices_;
  std::int64_t newest_us_{0};  // of the current window
};

}  // namespace evmocap::markers
