#pragma once

/// @file
/// The CNN detector's input: per window, four channels over cells of downscale x downscale
/// pixels, each log-compressed so that light levels and sensors far apart give about the same
/// range (a cell's count c, scaled to a 20 ms window, is log(1 + c) / log(256)):
/// - 0: ON events, 1: OFF events (the drone's outline, its shadow, the floor);
/// - 2: polarity changes (an event of the other polarity than its pixel's last: a propeller
///   flickers, a moving edge gives runs of one polarity);
/// - 3: repeated blade-pass periods, as the rotor detector counts them (a rise whose period lies
///   in the blade-pass band and repeats the one before within a tolerance).
/// Allocation-free per event: BladePassPixels' per-pixel arrays and one counter per cell and
/// channel.

#include <cmath>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/detect/blade_pass.hpp>
#include <span>
#include <vector>

namespace evmocap::detect {

inline constexpr int kCnnInputChannels = 4;
inline constexpr int kRotorChannel = 3;  ///< repeated blade-pass periods
/// A cell's value is log(1 + c) / log(kCnnCountLogBase) of its count c in 20 ms.
inline constexpr double kCnnCountLogBase = 256.0;
[[nodiscard]] inline double cnn_channel_value(double count_per_20ms) {
  return std::log1p(count_per_20ms) / std::log(kCnnCountLogBase);
}
/// The count in 20 ms that a cell's value stands for.
[[nodiscard]] inline double cnn_channel_count(double value) {
  return std::expm1(value * std::log(kCnnCountLogBase));
}

struct CnnInputConfig {
  SensorGeometry sensor{};
  std::int64_t window_us{20000};
  std::int64_t phase_us{0};  ///< windows end at phase_us + k x window_us, 0 <= phase < window
  int downscale{4};
  double min_blade_pass_hz{80.0};
  double max_blade_pass_hz{2000.0};
  double period_tolerance{0.25};
};

/// @brief One window's input, channel-major (channel, row, column), valid until the next.
struct CnnFrame {
  std::int64_t t_end_us{0};  ///< the window's end: the time its boxes describe
  std::size_t events{0};
  int width{0};
  int height{0};
  std::span<const float> values;  ///< kCnnInputChannels x height x width

  [[nodiscard]] float at(int channel, int row, int column) const {
    return values[(static_cast<std::size_t>(channel) * static_cast<std::size_t>(height) +
                   static_cast<std::size_t>(row)) *
                      static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(column)];
  }
};

/// @brief Builds CnnFrames from a time-ordered stream, window by window (windows on multiples of
/// window_us, shifted by phase_us; windows without events make no frame).
class CnnInput {
 public:
  /// @throws ConfigError for a sensor without a size, a window outside (0, 10 s], a downscale
  /// outside [1, 64] or a blade-pass band or tolerance that is not one.
  explicit CnnInput(CnnInputConfig config);

  /// Adds events in time order; calls `on_frame(const CnnFrame&)` for each window they complete.
  template <class OnFrame>
  void push(EventSpan events, OnFrame&& on_frame) {
    for (const Event& e : events) {
      if (e.t_us >= window_end_us_) [[unlikely]] {
        if (!started_) {
          start(e.t_us);
        } else {
          end_window(e.t_us, on_frame);
        }
      }
      if (e.x >= config_.sensor.width || e.y >= config_.sensor.height) [[unlikely]] {
        ++off_sensor_;
        continue;
      }
      const std::size_t pixel = static_cast<std::size_t>(e.y) * config_.sensor.width + e.x;
      const std::size_t cell = cell_row_offset_of_y_[e.y] + cell_column_of_x_[e.x];
      ++window_events_;
      counts_[(e.polarity == kOn ? 0 : plane_) + cell] += 1;
      const BladePassPixels::Step step = blade_pass_.step(pixel, e.t_us, e.polarity);
      counts_[2 * plane_ + cell] += static_cast<std::uint32_t>(step.polarity_changed);
      counts_[3 * plane_ + cell] += static_cast<std::uint32_t>(step.vote);
    }
  }

  /// Ends the stream: the window holding the last events makes its frame.
  template <class OnFrame>
  void flush(OnFrame&& on_frame) {
    if (started_ && window_events_ > 0) end_window(window_end_us_, on_frame);
  }

  [[nodiscard]] const CnnInputConfig& config() const { return config_; }
  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  [[nodiscard]] std::uint64_t off_sensor_events() const { return off_sensor_; }

 private:
  void start(std::int64_t t_us);
  /// Fills frame_ from counts_ and clears them.
  void make_frame();

  template <class OnFrame>
  void end_window(std::int64_t t_us, OnFrame&& on_frame) {
    const std::int64_t end_us = window_end_us_;
    const std::size_t events = window_events_;
    move_to(t_us);
    if (events == 0) return;
    make_frame();
    on_frame(CnnFrame{end_us, events, width_, height_, std::span<const float>(frame_)});
  }
  void move_to(std::int64_t t_us);

  CnnInputConfig config_;
  int width_{0};
  int height_{0};
  std::size_t plane_{0};
  BladePassPixels blade_pass_;
  float count_scale_{1.0f};                          // to a 20 ms window
  std::vector<std::uint32_t> cell_column_of_x_;      // per sensor column
  std::vector<std::uint32_t> cell_row_offset_of_y_;  // per sensor row: cell row x width
  std::vector<std::uint32_t> counts_;                // per channel and cell, this window
  std::vector<float> frame_;
  std::size_t window_events_{0};
  std::int64_t window_end_us_{0};
  bool started_{false};
  std::uint64_t off_sensor_{0};
};

}  // namespace evmocap::detect
