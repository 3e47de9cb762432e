#pragma once

/// @file
/// @brief Merging several time-ordered event sources into one time-ordered stream.

#include <cstddef>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <limits>
#include <span>
#include <vector>

namespace evmocap {

/// @brief Merges time-ordered spans into `out` (appended), stable across sources: on equal
/// times, events of an earlier source come first.
/// @param sources each in non-decreasing time order.
/// @param out receives all events of all sources in non-decreasing time order.
void merge_time_ordered(std::span<const EventSpan> sources, EventBuffer& out);

/// @brief Incremental k-way merge of streams that arrive in batches, for example several
/// cameras read batch by batch. Each source's batches must be in time order. Events are released
/// only up to the time that every still-open source has reached, so the output stays ordered.
class StreamMerger {
 public:
  /// @param source_count number of input streams; must be at least 1.
  explicit StreamMerger(std::size_t source_count);

  /// @brief Adds the next batch of one source.
  /// @throws ConfigError if `source` is out of range, closed, or the batch goes back in time.
  void push(std::size_t source, EventSpan batch);
  /// @brief Marks a source as finished; its remaining events become releasable.
  void close(std::size_t source);
  /// @brief Appends to `out` every event that can no longer be preceded by a future push.
  /// @return the number of events appended.
  std::size_t pop_ready(EventBuffer& out);
  /// @return true when every source is closed and everything was popped.
  [[nodiscard]] bool finished() const;

 private:
  struct Source {
    EventBuffer pending;
    std::size_t read_index{0};
    std::int64_t last_t_us{std::numeric_limits<std::int64_t>::min()};
    bool closed{false};
  };
  std::vector<Source> sources_;
};

}  // namespace evmocap
