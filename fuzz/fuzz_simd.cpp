// Differential libFuzzer target for a reader with a vectorised path, chosen at compile time
// (EVMOCAP_FUZZ_FORMAT): EVT 3.0 (the AVX-512 or AVX2 block decoder) or text (the 32-byte line
// parser). The input read with ReaderOptions::simd on and off must give the same events, triggers,
// counts and errors. On a CPU without the instructions both runs take the plain path and the
// target only checks determinism.

#include <cstddef>
#include <cstdint>
#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>
#include <string>

namespace {

struct Result {
  evmocap::EventBuffer events;
  std::vector<evmocap::Trigger> triggers;
  evmocap::io::ReadCounters counters;
  std::string error;
};

Result decode(const std::uint8_t* data, std::size_t size, bool simd) {
  evmocap::io::ReaderOptions options;
  options.format = evmocap::io::FileFormat::EVMOCAP_FUZZ_FORMAT;
  options.simd = simd;
  options.batch_events = 1000;
  Result result;
  try {
    auto reader = evmocap::io::open_event_reader(
        evmocap::io::ByteReader::from_memory({data, size}, "fuzz-input"), options);
    while (const auto batch = reader->next()) {
      result.events.insert(result.events.end(), batch->events.begin(), batch->events.end());
      result.triggers.insert(result.triggers.end(), batch->triggers.begin(), batch->triggers.end());
    }
    result.counters = reader->counters();
  } catch (const evmocap::Error& e) {
    result.error = e.what();
  }
  return result;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const Result a = decode(data, size, false);
  const Result b = decode(data, size, true);
  if (a.error != b.error || a.events != b.events || a.triggers != b.triggers ||
      a.counters.events_outside_sensor != b.counters.events_outside_sensor ||
      a.counters.invalid_words != b.counters.invalid_words ||
      a.counters.time_clamped != b.counters.time_clamped ||
      a.counters.time_high_words != b.counters.time_high_words ||
      a.counters.first_problem_offset != b.counters.first_problem_offset) {
    __builtin_trap();
  }
  return 0;
}
