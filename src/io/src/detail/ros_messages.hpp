#pragma once

// Internal: event messages inside ROS bags, independent of the container (ROS 1 bag, ROS 2
// sqlite, MCAP). Message parsing (ROS 1 serialisation and CDR), and the decoders of
// event_camera_msgs/EventPacket payloads, with their state kept from message to message.

#include <cstdint>
#include <evmocap/io/event_reader.hpp>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "evt_decoders.hpp"
#include "reader_base.hpp"

namespace evmocap::io::detail {

/// How a message is serialised.
enum class RosSerialization { kRos1, kCdr };

/// The message types evmocap reads.
enum class RosEventType {
  kEventPacket,  ///< event_camera_msgs/EventPacket (and event_array_msgs/EventArray)
  kEventArray,   ///< dvs_msgs/EventArray, prophesee_event_msgs/EventArray
};

/// The event type a ROS type name denotes ("event_camera_msgs/msg/EventPacket", ...), if any.
[[nodiscard]] std::optional<RosEventType> ros_event_type(std::string_view type_name);

/// One message's bytes and where they are, for error messages.
struct RosMessage {
  std::span<const std::uint8_t> data{};
  /// Offset of the message (or its chunk) in the file; nullopt where the container has no byte
  /// offsets (sqlite), in which case errors name the message and give offsets within it.
  std::optional<std::uint64_t> file_offset{};
};

/// Turns event messages into events, incrementally: a large message is spread over several
/// batches, and codec state (evt3 time, row) carries over from one message to the next.
class RosEventDecoder {
 public:
  RosEventDecoder(RosEventType type, RosSerialization serialization, const ReaderOptions& options);

  /// Parses a message and makes its events pending. @throws FormatError on a malformed message
  /// or an unsupported encoding.
  /// @param label names the file (and message) in errors.
  void start(const RosMessage& message, FileInfo& info, ReadCounters& counters,
             const std::string& label);
  /// Decodes pending events into `output`. @return true when the message is exhausted.
  bool decode(DecodeOutput& output, ReadCounters& counters, TimeGuard& guard,
              const std::string& file);
  [[nodiscard]] bool pending() const { return pending_; }

 private:
  void start_packet(const RosMessage& message, FileInfo& info, const std::string& label);
  void start_array(const RosMessage& message, FileInfo& info, const std::string& label);
  bool decode_libcaer(DecodeOutput& output, ReadCounters& counters, TimeGuard& guard,
                      const std::string& file);
  bool decode_libcaer_cmp(DecodeOutput& output, ReadCounters& counters, TimeGuard& guard,
                          const std::string& file);
  bool decode_array(DecodeOutput& output, ReadCounters& counters, TimeGuard& guard,
                    const std::string& file);

  enum class Encoding { kEvt3, kLibcaer, kLibcaerCmp, kArray };

  RosEventType type_;
  RosSerialization serialization_;
  std::optional<SensorGeometry> forced_geometry_;
  bool simd_;
  SensorGeometry limits_{65535, 65535};
  Encoding encoding_{Encoding::kEvt3};
  std::string encoding_name_;
  std::unique_ptr<Evt3Decoder> evt3_;
  bool pending_{false};
  std::span<const std::uint8_t> payload_{};
  std::size_t position_{0};
  std::uint64_t payload_offset_{0};
  std::uint64_t time_base_ns_{0};
  // libcaer: the high part advances when the 31-bit µs counter rolls over inside a message.
  std::uint64_t libcaer_high_ns_{0};
  std::uint64_t libcaer_last_low_{0};
  // libcaer_cmp state, reset for every message.
  std::uint64_t cmp_time_high_{0};
  std::uint32_t cmp_time_low_{0};
  std::uint32_t cmp_x_{0};
  std::uint32_t cmp_base_y_{0};
  std::uint8_t cmp_polarity_{0};
  // dvs_msgs/EventArray
  std::size_t array_count_{0};
  std::size_t array_index_{0};
};

}  // namespace evmocap::io::detail
