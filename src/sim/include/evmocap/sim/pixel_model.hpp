#pragma once

/// @file
/// @brief The DVS pixel array. Each pixel low-passes the log of its illuminance (photoreceptor,
/// first order, bandwidth rising with light) and emits an event each time the filtered value
/// moves one contrast threshold away from the level of its last event. Within a segment of
/// constant input the filter's response is an exponential, so crossing times are solved
/// exactly rather than sampled.

#include <cmath>
#include <cstdint>
#include <evmocap/sim/scenario.hpp>
#include <limits>
#include <random>
#include <vector>

namespace evmocap::sim {

/// @brief The state of every pixel, in flat arrays.
class PixelArray {
 public:
  /// @param seed draws the per-pixel threshold mismatch.
  PixelArray(std::size_t pixel_count, const PixelConfig& config, std::uint64_t seed)
      : config_(config),
        log_filtered_(pixel_count, 0.0f),
        log_reference_(pixel_count, 0.0f),
        threshold_on_(pixel_count),
        threshold_off_(pixel_count),
        last_event_s_(pixel_count, -std::numeric_limits<double>::infinity()),
        refractory_s_(config.refractory_us * 1e-6) {
    std::mt19937_64 random(seed);
    std::normal_distribution<double> mismatch(0.0, 1.0);
    constexpr double kMinimumThreshold = 0.01;
    for (std::size_t i = 0; i < pixel_count; ++i) {
      threshold_on_[i] = static_cast<float>(std::max(
          kMinimumThreshold, config.threshold_on + config.threshold_sigma * mismatch(random)));
      threshold_off_[i] = static_cast<float>(std::max(
          kMinimumThreshold, config.threshold_off + config.threshold_sigma * mismatch(random)));
    }
  }

  [[nodiscard]] std::size_t size() const { return log_filtered_.size(); }
  [[nodiscard]] const PixelConfig& config() const { return config_; }

  /// @brief Sets a pixel at rest at `lux` (filter settled, reference at the same level).
  void settle(std::size_t pixel, double lux) {
    const float level = static_cast<float>(std::log(lux + config_.dark_lux));
    log_filtered_[pixel] = level;
    log_reference_[pixel] = level;
  }

  /// @return the photoreceptor time constant at an illuminance.
  [[nodiscard]] double time_constant_s(double lux) const {
    const double cutoff_hz =
        config_.cutoff_max_hz * lux / (lux + config_.cutoff_half_lux) + kMinimumCutoff_hz;
    return 1.0 / (2.0 * 3.14159265358979323846 * cutoff_hz);
  }

  /// @brief Integrates one pixel over [t_begin_s, t_end_s) with constant illuminance `lux`,
  /// calling emit(t_s, polarity) for each event, in time order.
  ///
  /// An event resets the pixel's reference to the filtered level, and during the refractory
  /// period the reference follows the level (the change detector is held in reset), so
  /// change that happens within it is not reported: a fast step of k thresholds gives k
  /// events only when the refractory period is short against the photoreceptor's rise.
  template <class Emit>
  inline void integrate(std::size_t pixel, double t_begin_s, double t_end_s, double lux,
                        Emit&& emit) {
    const double input = std::log(lux + config_.dark_lux);
    const double tau_s = time_constant_s(lux);
    double level = log_filtered_[pixel];
    double reference = log_reference_[pixel];
    double last_event_s = last_event_s_[pixel];
    const double on = threshold_on_[pixel];
    const double off = threshold_off_[pixel];
    const auto evolve = [&](double from_s, double to_s) {
      level = input + (level - input) * std::exp(-(to_s - from_s) / tau_s);
    };
    double t = t_begin_s;
    while (t < t_end_s) {
      const double refractory_end_s = last_event_s + refractory_s_;
      if (t < refractory_end_s) {  // held in reset: the reference follows the level
        const double until_s = std::min(refractory_end_s, t_end_s);
        evolve(t, until_s);
        reference = level;
        t = until_s;
        continue;
      }
      double target;
      bool polarity;
      if (input >= reference + on) {
        target = reference + on;
        polarity = true;
      } else if (input <= reference - off) {
        target = reference - off;
        polarity = false;
      } else {
        break;  // the filter settles before the next threshold
      }
      // level(t + d) = input + (level - input) exp(-d / tau) reaches target at d:
      const double crossing_s = (polarity ? level >= target : level <= target)
                                    ? t
                                    : t + tau_s * std::log((level - input) / (target - input));
      if (crossing_s >= t_end_s) break;
      level = target;
      reference = target;
      t = crossing_s;
      last_event_s = crossing_s;
      emit(crossing_s, polarity);
    }
    if (t < t_end_s) evolve(t, t_end_s);
    log_filtered_[pixel] = static_cast<float>(level);
    log_reference_[pixel] = static_cast<float>(reference);
    last_event_s_[pixel] = last_event_s;
  }

  /// @return true when a pixel's filter is within `tolerance` (log units) of the input `lux`.
  [[nodiscard]] bool settled(std::size_t pixel, double lux, double tolerance = 1e-3) const {
    return std::abs(static_cast<double>(log_filtered_[pixel]) - std::log(lux + config_.dark_lux)) <
           tolerance;
  }

  [[nodiscard]] float log_filtered(std::size_t pixel) const { return log_filtered_[pixel]; }
  [[nodiscard]] float log_reference(std::size_t pixel) const { return log_reference_[pixel]; }
  [[nodiscard]] float threshold_on(std::size_t pixel) const { return threshold_on_[pixel]; }
  [[nodiscard]] float threshold_off(std::size_t pixel) const { return threshold_off_[pixel]; }
  [[nodiscard]] double last_event_s(std::size_t pixel) const { return last_event_s_[pixel]; }

 private:
  static constexpr double kMinimumCutoff_hz = 1.0;  // keeps tau finite in the dark

  PixelConfig config_;
  std::vector<float> log_filtered_;
  std::vector<float> log_reference_;
  std::vector<float> threshold_on_;
  std::vector<float> threshold_off_;
  std::vector<double> last_event_s_;
  double refractory_s_;
};

}  // namespace evmocap::sim
