#pragma once

/// @file
/// The per-pixel measure both detectors count: a pixel's *rise* is an ON event after an OFF one;
/// each rise gives the period since the pixel's last rise, and a period in the blade-pass band
/// that repeats the one before it (within a relative tolerance) is a vote for a rotor there.
/// Three flat per-pixel arrays; one step per event, allocation-free.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <vector>

namespace evmocap::detect {

class BladePassPixels {
 public:
  struct Step {
    bool polarity_changed;  ///< the pixel's last event had the other polarity
    bool vote;              ///< a rise repeating its last period, in the band
  };

  /// @throws ConfigError for a band that is not 0 < min < max or a tolerance outside (0, 1).
  BladePassPixels(std::size_t pixels, double min_blade_pass_hz, double max_blade_pass_hz,
                  double period_tolerance);

  [[nodiscard]] Step step(std::size_t pixel, std::int64_t t_us, std::uint8_t polarity) {
    const std::uint8_t before = polarity_[pixel];
    polarity_[pixel] = polarity;
    Step result{before != polarity && before < 2, false};
    if (polarity != kOn || before != kOff) return result;
    const auto now = static_cast<std::uint32_t>(t_us);  // periods fit in 32 bits
    const std::uint32_t period = now - last_rise_[pixel];
    const std::uint32_t previous = period_[pixel];
    last_rise_[pixel] = now;
    period_[pixel] = period;
    const std::uint32_t difference = period > previous ? period - previous : previous - period;
    result.vote = period >= min_period_us_ && period <= max_period_us_ &&
                  static_cast<double>(difference) <= tolerance_ * period;
    return result;
  }

 private:
  std::uint32_t min_period_us_{0};
  std::uint32_t max_period_us_{0};
  double tolerance_{0.25};
  std::vector<std::uint8_t> polarity_;    // its last event's, 2 for none yet
  std::vector<std::uint32_t> last_rise_;  // low 32 bits of its last rise's time
  std::vector<std::uint32_t> period_;     // its last period
};

}  // namespace evmocap::detect
