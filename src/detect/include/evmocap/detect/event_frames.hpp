#pragma once

/// @file
/// Event frames: events accumulated over windows into images a detector reads.
///
/// Windows are `window_us` long and start every `stride_us` (sliding when the stride is shorter),
/// aligned to multiples of the stride. Three kinds:
/// - polarity histograms: per pixel, how many ON and how many OFF events (2 channels);
/// - time surfaces: per pixel and polarity, exp(-age / tau) of its newest event at the window's
///   end (2 channels);
/// - stacked time bins: the window cut into `time_bins` equal bins, each a polarity histogram
///   (2 x bins channels, oldest first).
/// A frame may be downscaled by an integer factor (a block of factor x factor pixels is one).
/// Frames are channel-major floats (channel, row, column), as a network takes them.
///
/// The per-event work is one table lookup and one increment into a flat array, allocation-free;
/// everything else (summing a sliding window's parts, the time surface's decay) is per window.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <span>
#include <string_view>
#include <vector>

namespace evmocap::detect {

enum class FrameKind : std::uint8_t {
  kPolarityHistogram,
  kTimeSurface,
  kTimeBins,
};

/// @return "histogram", "time-surface" or "time-bins".
[[nodiscard]] std::string_view to_string(FrameKind kind);
/// @throws ConfigError for another name.
[[nodiscard]] FrameKind frame_kind_from_string(std::string_view name);

struct EventFrameConfig {
  FrameKind kind{FrameKind::kPolarityHistogram};
  SensorGeometry sensor{};
  std::int64_t window_us{20000};
  std::int64_t stride_us{20000};  ///< a multiple of the part a window is summed from (below)
  int downscale{1};               ///< output pixel = a block of downscale x downscale
  int time_bins{5};               ///< kTimeBins: bins per window; window_us a multiple of it
  double time_surface_tau_us{5000.0};
};

/// @brief One window's frame. `values` stays valid until the next frame is made.
struct EventFrame {
  std::int64_t t_begin_us{0};
  std::int64_t t_end_us{0};  ///< exclusive: the time the frame describes
  std::size_t events{0};     ///< events in the window
  int channels{0};
  int width{0};
  int height{0};
  std::span<const float> values;  ///< channels x height x width

  [[nodiscard]] float at(int channel, int row, int column) const {
    return values[(static_cast<std::size_t>(channel) * static_cast<std::size_t>(height) +
                   static_cast<std::size_t>(row)) *
                      static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(column)];
  }
};

/// @brief Accumulates a time-ordered event stream into frames, window by window.
///
/// Windows without any event are skipped (a gap in the stream makes no frames), so a jump in
/// time cannot make it loop. Events off the sensor are counted and left out.
class EventFrameBuilder {
 public:
  /// @throws ConfigError for a sensor without a size, a window, stride, bin count, downscale or
  /// tau that is not positive, or a stride or window that is not a whole number of parts.
  explicit EventFrameBuilder(EventFrameConfig config);

  /// Adds events (in time order; one earlier than the one before counts in the window it falls
  /// in, and is counted in `late_events`); calls `on_frame(const EventFrame&)` for each window
  /// the events have completed.
  template <class OnFrame>
  void push(EventSpan events, OnFrame&& on_frame) {
    for (const Event& e : events) {
      if (e.t_us >= part_end_us_) [[unlikely]] {
        advance(e.t_us, on_frame);
      }
      if (e.x >= config_.sensor.width || e.y >= config_.sensor.height) [[unlikely]] {
        ++off_sensor_;
        continue;
      }
      late_events_ += e.t_us < last_t_us_;
      last_t_us_ = e.t_us;
      const std::uint32_t pixel = column_of_x_[e.x] + row_offset_of_y_[e.y];
      const std::size_t channel = e.polarity == kOn ? 0 : 1;
      if (config_.kind == FrameKind::kTimeSurface) {
        newest_us_[channel * plane_ + pixel] = e.t_us;
      } else {
        part_data_[channel * plane_ + pixel] += 1.0f;
      }
      ++part_events_;
    }
  }

  /// Ends the stream: calls `on_frame` for the windows holding the events not yet framed.
  template <class OnFrame>
  void flush(OnFrame&& on_frame) {
    if (started_) advance(part_end_us_ + config_.window_us, on_frame);
  }

  [[nodiscard]] const EventFrameConfig& config() const { return config_; }
  [[nodiscard]] int channels() const { return channels_; }
  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  [[nodiscard]] std::uint64_t off_sensor_events() const { return off_sensor_; }
  [[nodiscard]] std::uint64_t late_events() const { return late_events_; }
  [[nodiscard]] std::uint64_t frames() const { return frames_; }

 private:
  /// Closes parts until the one holding `t_us` is open, making the frames of windows that end
  /// on the way.
  template <class OnFrame>
  void advance(std::int64_t t_us, OnFrame&& on_frame) {
    if (!started_) {
      start(t_us);
      return;
    }
    while (t_us >= part_end_us_) {
      if (close_part() && window_events_ > 0) {
        on_frame(make_frame());
        ++frames_;
      }
      // A gap: skip straight to the part holding t_us once no window reaches back to an event.
      if (window_events_ == 0 && t_us - part_end_us_ >= config_.window_us) {
        skip_to(t_us);
        return;
      }
      part_end_us_ += part_us_;
      open_part();
    }
  }

  void start(std::int64_t t_us);
  /// Closes the open part. @return whether a window ends with it.
  bool close_part();
  void skip_to(std::int64_t t_us);
  /// Points the per-event increments at the part ending at part_end_us_.
  void open_part();
  [[nodiscard]] EventFrame make_frame();

  EventFrameConfig config_;
  int width_{0};
  int height_{0};
  int channels_{0};
  std::size_t plane_{0};     // pixels of one channel
  std::int64_t part_us_{0};  // a window is made of whole parts
  std::size_t parts_per_window_{0};
  std::vector<std::uint32_t> column_of_x_;      // per sensor column: output column
  std::vector<std::uint32_t> row_offset_of_y_;  // per sensor row: output row x width
  std::vector<float> part_;                     // the open part's 2 channels
  float* part_data_{nullptr};                   // where the open part counts: part_, or frame_
  bool direct_{false};                          // time bins, window by window: counted in place
  std::vector<std::vector<float>> ring_;        // the window's closed parts, oldest at ring_head_
  std::vector<std::size_t> ring_events_;
  std::size_t ring_head_{0};
  std::vector<float> sum_;               // histograms: the ring's sum
  std::vector<std::int64_t> newest_us_;  // time surfaces: per pixel and polarity
  std::vector<float> frame_;
  std::size_t part_events_{0};
  std::size_t window_events_{0};
  std::int64_t part_end_us_{0};
  std::int64_t last_t_us_{0};
  bool started_{false};
  std::uint64_t off_sensor_{0};
  std::uint64_t late_events_{0};
  std::uint64_t frames_{0};
};

}  // namespace evmocap::detect
