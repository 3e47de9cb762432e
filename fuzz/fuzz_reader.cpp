// libFuzzer target for one event file reader, chosen at compile time (EVMOCAP_FUZZ_FORMAT).
// Any input must end in events or an evmocap::Error; never a crash, a hang or a leak. Where the
// format can put events back in order, reading so must hand out as many events, in time order.

#include <cstddef>
#include <cstdint>
#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>
#include <optional>

namespace {

/// @return the events read, or nullopt on an evmocap::Error.
std::optional<std::size_t> read(const std::uint8_t* data, std::size_t size,
                                std::int64_t reorder_us) {
  evmocap::io::ReaderOptions options;
  options.format = evmocap::io::FileFormat::EVMOCAP_FUZZ_FORMAT;
  options.batch_events = 4096;
  options.reorder_us = reorder_us;
  try {
    auto reader = evmocap::io::open_event_reader(
        evmocap::io::ByteReader::from_memory({data, size}, "fuzz-input"), options);
    std::int64_t last = INT64_MIN;
    std::size_t events = 0;
    while (const auto batch = reader->next()) {
      for (const evmocap::Event& e : batch->events) {
        // The contract every reader keeps: time never goes backwards.
        if (e.t_us < last) __builtin_trap();
        last = e.t_us;
      }
      events += batch->events.size();
    }
    return events;
  } catch (const evmocap::Error&) {
    return std::nullopt;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::optional<std::size_t> clamped = read(data, size, 0);
  if (evmocap::io::can_reorder(evmocap::io::FileFormat::EVMOCAP_FUZZ_FORMAT)) {
    const std::optional<std::size_t> reordered = read(data, size, 2000);
    if (clamped && reordered && *clamped != *reordered) __builtin_trap();
  }
  return 0;
}
