#pragma once

// Internal: what every concrete reader shares — scratch buffers allocated once, the time-order
// guard, and problem bookkeeping.

#include <cstdint>
#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace evmocap::io::detail {

/// Keeps decoded time non-decreasing: small backward steps are clamped and counted, large ones
/// are reported by the caller's policy (an error by default). With a reorder horizon, a step
/// back of up to that keeps its time (and is counted): the reader's caller puts it back in order.
class TimeGuard {
 public:
  explicit TimeGuard(std::int64_t max_backward_step_us, std::int64_t reorder_horizon_us = 0)
      : tolerance_us_(max_backward_step_us), horizon_us_(reorder_horizon_us) {}

  /// @return the time to use for `t_us`; throws FormatError for a large backward step.
  std::int64_t admit(std::int64_t t_us, ReadCounters& counters, const std::string& file,
                     std::uint64_t offset) {
    if (t_us >= last_t_us_) [[likely]] {
      last_t_us_ = t_us;
      return t_us;
    }
    return step_back(t_us, counters, file, offset);
  }
  /// @return true when `t_us` would be a backward step larger than the tolerance.
  [[nodiscard]] bool is_large_backward_step(std::int64_t t_us) const {
    return last_t_us_ != kNoTime && t_us < last_t_us_ &&
           backward_step_us(t_us) > static_cast<std::uint64_t>(tolerance_us_);
  }
  /// How far `t_us` lies before the last time, for `t_us < last_t_us()`; unsigned because
  /// a file may hold any two int64 times, whose difference overflows int64.
  [[nodiscard]] std::uint64_t backward_step_us(std::int64_t t_us) const {
    return static_cast<std::uint64_t>(last_t_us_) - static_cast<std::uint64_t>(t_us);
  }
  [[nodiscard]] std::int64_t last_t_us() const { return last_t_us_; }
  /// Records a time a decoder already checked against last_t_us() in its own fast path.
  void set_last_t_us(std::int64_t t_us) { last_t_us_ = t_us; }
  [[nodiscard]] bool started() const { return last_t_us_ != kNoTime; }
  /// @return whether steps back within a horizon keep their time (ReaderOptions::reorder_us).
  [[nodiscard]] bool reorders() const { return horizon_us_ > 0; }

  static constexpr std::int64_t kNoTime = std::numeric_limits<std::int64_t>::min();

 private:
  std::int64_t step_back(std::int64_t t_us, ReadCounters& counters, const std::string& file,
                         std::uint64_t offset);
  std::int64_t tolerance_us_;
  std::int64_t horizon_us_;
  std::int64_t last_t_us_{kNoTime};
};

/// Unwraps an unsigned 32-bit microsecond counter (DAT, AEDAT 2.0: it wraps after 71.6 min): a
/// value far below the previous one is the counter starting over.
class Wrapped32Time {
 public:
  /// @param base_us added to every time (a header's time base).
  explicit Wrapped32Time(std::int64_t base_us = 0) : offset_us_(base_us) {}
  /// @return the full time of a raw counter value.
  std::int64_t unwrap(std::uint32_t raw) {
    if (seen_ && raw < last_raw_ && last_raw_ - raw > (1u << 31))
      offset_us_ += std::int64_t{1} << 32;
    last_raw_ = raw;
    seen_ = true;
    return offset_us_ + raw;
  }
  /// Shifts all later times (a timestamp reset continuing where time was).
  void shift(std::int64_t us) { offset_us_ += us; }

 private:
  std::int64_t offset_us_;
  std::uint32_t last_raw_{0};
  bool seen_{false};
};

/// Where decoders write: a bounded event array and the trigger list.
struct DecodeOutput {
  Event* out{nullptr};      ///< next free slot
  Event* out_end{nullptr};  ///< one past the last slot
  std::vector<Trigger>* triggers{nullptr};
  [[nodiscard]] std::size_t room() const { return static_cast<std::size_t>(out_end - out); }
};

/// Base of the concrete readers over a ByteReader.
class ReaderBase : public EventReader {
 public:
  [[nodiscard]] std::uint64_t bytes_consumed() const override { return bytes_.offset(); }
  [[nodiscard]] std::uint64_t bytes_total() const override { return bytes_.size(); }

 protected:
  ReaderBase(ByteReader bytes, const ReaderOptions& options, FileFormat format);

  /// Starts a batch: clears the triggers and returns the full output area.
  DecodeOutput begin_batch();
  /// Ends a batch; nullopt when it holds nothing and the input is exhausted.
  std::optional<EventBatchView> end_batch(const DecodeOutput& output, bool input_exhausted);
  void note_problem(std::uint64_t offset) {
    if (!counters_.first_problem_offset) counters_.first_problem_offset = offset;
  }
  /// The next whole records (each `record_bytes` long) buffered in the input, at most
  /// `max_records`; empty at the end. A trailing partial record is consumed and counted as an
  /// invalid word. The caller consumes what it decodes.
  [[nodiscard]] std::span<const std::uint8_t> next_records(std::size_t record_bytes,
                                                           std::size_t max_records = SIZE_MAX);
  /// The geometry the file states, unless the options override it.
  void set_geometry(std::optional<SensorGeometry> stated);
  /// Decoding limits: the geometry, or `fallback` per axis when none is known.
  [[nodiscard]] SensorGeometry limits_or(SensorGeometry fallback) const {
    return info_.geometry.value_or(fallback);
  }

  ByteReader bytes_;
  ReaderOptions options_;
  TimeGuard guard_;
  std::size_t capacity_;
  std::unique_ptr<Event[]> events_;
  std::vector<Trigger> triggers_;
};

}  // namespace evmocap::io::detail
