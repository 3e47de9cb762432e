#include "detail/reader_base.hpp"

#include <algorithm>
#include <evmocap/core/error.hpp>

namespace evmocap::io::detail {

std::int64_t TimeGuard::step_back(std::int64_t t_us, ReadCounters& counters,
                                  const std::string& file, std::uint64_t offset) {
  const std::uint64_t step_us = backward_step_us(t_us);
  if (step_us <= static_cast<std::uint64_t>(horizon_us_)) {
    ++counters.time_reordered;
    counters.largest_backward_step_us = std::max(counters.largest_backward_step_us, step_us);
    return t_us;
  }
  if (step_us > static_cast<std::uint64_t>(tolerance_us_)) {
    throw FormatError("time goes backwards by " + std::to_string(step_us) + " us (from " +
                          std::to_string(last_t_us_) + " to " + std::to_string(t_us) + ")",
                      file, offset);
  }
  ++counters.time_clamped;
  counters.largest_backward_step_us = std::max(counters.largest_backward_step_us, step_us);
  return last_t_us_;
}

ReaderBase::ReaderBase(ByteReader bytes, const ReaderOptions& options, FileFormat format)
    : bytes_(std::move(bytes)),
      options_(options),
      guard_(options.max_backward_step_us, options.reorder_us),
      capacity_(options.batch_events),
      events_(std::make_unique_for_overwrite<Event[]>(options.batch_events)) {
  if (options.batch_events < 64) throw ConfigError("batch_events", "must be at least 64");
  if (options.max_backward_step_us < 0) {
    throw ConfigError("max_backward_step_us", "must be >= 0");
  }
  if (options.reorder_us < 0) throw ConfigError("reorder_us", "must be >= 0");
  if (options.reorder_us > 0 && !can_reorder(format)) {
    throw ConfigError("reorder_us", "events cannot be put back in order in " +
                                        std::string(describe(format)) + " files");
  }
  info_.format = format;
}

DecodeOutput ReaderBase::begin_batch() {
  triggers_.clear();
  return DecodeOutput{events_.get(), events_.get() + capacity_, &triggers_};
}

std::optional<EventBatchView> ReaderBase::end_batch(const DecodeOutput& output,
                                                    bool input_exhausted) {
  const auto n = static_cast<std::size_t>(output.out - events_.get());
  if (n == 0 && triggers_.empty() && input_exhausted) return std::nullopt;
  return EventBatchView{EventSpan(events_.get(), n), triggers_};
}

std::span<const std::uint8_t> ReaderBase::next_records(std::size_t record_bytes,
                                                       std::size_t max_records) {
  std::span<const std::uint8_t> window = bytes_.peek_some();
  if (window.size() < record_bytes) window = bytes_.peek(record_bytes);
  if (window.size() < record_bytes) {
    if (!window.empty()) {  // a partial record at the end of the file is discarded, and reported
      ++counters_.invalid_words;
      note_problem(bytes_.offset());
      bytes_.consume(window.size());
    }
    return {};
  }
  const std::size_t records = std::min(window.size() / record_bytes, max_records);
  return window.first(records * record_bytes);
}

void ReaderBase::set_geometry(std::optional<SensorGeometry> stated) {
  info_.geometry = options_.geometry ? options_.geometry : stated;
}

}  // namespace evmocap::io::detail
