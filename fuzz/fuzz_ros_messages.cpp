// libFuzzer target for the ROS message layer shared by all bag containers: the first byte picks
// the message type and serialisation, the rest is one message (then a second, to exercise codec
// state carried between messages).

#include <cstddef>
#include <cstdint>
#include <evmocap/core/error.hpp>

#include "detail/ros_messages.hpp"

using namespace evmocap::io;
using namespace evmocap::io::detail;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const RosEventType type = (data[0] & 1) ? RosEventType::kEventArray : RosEventType::kEventPacket;
  const RosSerialization serialization =
      (data[0] & 2) ? RosSerialization::kCdr : RosSerialization::kRos1;
  const std::span<const std::uint8_t> message(data + 1, size - 1);
  ReaderOptions options;
  FileInfo info;
  ReadCounters counters;
  TimeGuard guard(options.max_backward_step_us);
  std::vector<evmocap::Event> events(4096);
  std::vector<evmocap::Trigger> triggers;
  const std::string label = "fuzz-message";
  try {
    RosEventDecoder decoder(type, serialization, options);
    for (int repeat = 0; repeat < 2; ++repeat) {
      decoder.start(RosMessage{message, 0}, info, counters, label);
      while (decoder.pending()) {
        DecodeOutput output{events.data(), events.data() + events.size(), &triggers};
        decoder.decode(output, counters, guard, label);
        triggers.clear();
      }
    }
  } catch (const evmocap::Error&) {
  }
  return 0;
}
