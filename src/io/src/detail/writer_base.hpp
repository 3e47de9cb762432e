#pragma once

// Internal: what every writer shares — the output file, validation of incoming events, and
// triggers queued until the events around them are written.

#include <deque>
#include <evmocap/io/event_writer.hpp>
#include <limits>
#include <string>

#include "byte_writer.hpp"

namespace evmocap::io::detail {

class WriterBase : public EventWriter {
 public:
  void write_triggers(std::span<const Trigger> triggers) override;
  [[nodiscard]] std::uint64_t bytes_written() const override { return out_.offset(); }
  /// Writes the header if no event came, the triggers still queued, and moves the file into place.
  void close() override;

 protected:
  /// @param limits the largest sensor the format can describe.
  /// @param keeps_triggers whether the format stores triggers.
  WriterBase(const std::filesystem::path& path, const WriterOptions& options, std::string format,
             SensorGeometry limits, bool keeps_triggers);

  /// Writes the header once, before the first record: formats with a counter base need the
  /// first time for it.
  void ensure_header(std::int64_t first_t_us) {
    if (header_written_) return;
    write_header(first_t_us);
    header_written_ = true;
  }
  virtual void write_header(std::int64_t first_t_us) = 0;
  /// Writes one trigger among the events (formats that keep triggers).
  virtual void emit_trigger(const Trigger&) {}

  /// Validates a batch and advances last_t_us_.
  /// @throws ConfigError when events go back in time or leave the sensor.
  void check(EventSpan events);
  /// Writes, via `emit`, the queued triggers at or before `t_us` (all of them for max()).
  template <typename Emit>
  void flush_triggers(std::int64_t t_us, Emit&& emit) {
    while (!pending_triggers_.empty() && pending_triggers_.front().t_us <= t_us) {
      emit(pending_triggers_.front());
      pending_triggers_.pop_front();
      ++triggers_written_;
    }
  }

  ByteWriter out_;
  WriterOptions options_;
  std::string format_;
  SensorGeometry geometry_;
  std::int64_t last_t_us_{std::numeric_limits<std::int64_t>::min()};
  std::deque<Trigger> pending_triggers_;
  bool header_written_{false};

 private:
  bool keeps_triggers_;
};

/// The multiple of 2^bits at or below t (floor, also for negative t): the base that makes the
/// first time of a stream fit an unsigned counter of `bits` bits.
inline std::int64_t counter_base(std::int64_t t_us, int bits) {
  const std::int64_t period = std::int64_t{1} << bits;
  const std::int64_t q = t_us / period;
  return (t_us % period < 0 ? q - 1 : q) * period;
}

}  // namespace evmocap::io::detail
