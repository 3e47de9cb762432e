// libFuzzer target for one event file reader, chosen at compile time (EVMOCAP_FUZZ_FORMAT).
// Any input must end in events or an evmocap::Error; never a crash, a hang or a leak.

#include <cstddef>
#include <cstdint>
#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  evmocap::io::ReaderOptions options;
  options.format = evmocap::io::FileFormat::EVMOCAP_FUZZ_FORMAT;
  options.batch_events = 4096;
  try {
    auto reader = evmocap::io::open_event_reader(
        evmocap::io::ByteReader::from_memory({data, size}, "fuzz-input"), options);
    std::int64_t last = INT64_MIN;
    while (const auto batch = reader->next()) {
      for (const evmocap::Event& e : batch->events) {
        // The contract every reader keeps: time never goes backwards.
        if (e.t_us < last) __builtin_trap();
        last = e.t_us;
      }
    }
  } catch (const evmocap::Error&) {
  }
  return 0;
}
