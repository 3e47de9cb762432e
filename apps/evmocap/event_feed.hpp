#pragma once

// Feeding a file's events to a stage as a live sensor delivers them (at most 4096 events or
// 1 ms at a time), so that the latency a command measures is that of a stream, not of a whole
// file handed over at once.

#include <algorithm>
#include <chrono>
#include <evmocap/core/error.hpp>
#include <evmocap/core/event_slicing.hpp>
#include <evmocap/io/event_reader.hpp>
#include <optional>
#include <string>

#include "progress.hpp"

namespace evmocap::cli {

struct FeedResult {
  std::uint64_t events{0};
  double processing_s{0.0};  ///< inside `take`
};

/// Reads `reader` to its end from `batch` (its first batch, already read), refusing events
/// outside `sensor` (a file that does not state its size may hold pixels the camera cannot
/// have), and calls `take(delivery, start)` per delivery, `start` when it was handed over.
/// @throws FormatError naming `events_file` and the byte.
template <class Take>
FeedResult feed_events(io::EventReader& reader, std::optional<io::EventBatchView> batch,
                       SensorGeometry sensor, const std::string& events_file,
                       const std::string& camera_file, ProgressBar& progress, Take&& take) {
  constexpr std::size_t kDeliveryEvents = 4096;
  constexpr std::int64_t kDeliverySpanUs = 1000;
  FeedResult result;
  for (; batch; batch = reader.next()) {
    const EventSpan all = batch->events;
    const auto outside = std::find_if(all.begin(), all.end(), [&](const Event& e) {
      return e.x >= sensor.width || e.y >= sensor.height;
    });
    if (outside != all.end())
      throw FormatError("an event at x=" + std::to_string(outside->x) +
                            ", y=" + std::to_string(outside->y) + " lies outside the " +
                            std::to_string(sensor.width) + "x" + std::to_string(sensor.height) +
                            " sensor of " + camera_file,
                        events_file, reader.bytes_consumed());
    for (EventSpan rest = all; !rest.empty();) {
      const EventSpan delivery = next_delivery(rest, kDeliveryEvents, kDeliverySpanUs);
      rest = rest.subspan(delivery.size());
      const auto start = std::chrono::steady_clock::now();
      take(delivery, start);
      result.processing_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    result.events += all.size();
    progress.update(reader.bytes_consumed(), reader.bytes_total());
  }
  return result;
}

}  // namespace evmocap::cli
