#include "detail/ros_messages.hpp"

#include <bit>
#include <cstring>
#include <evmocap/core/error.hpp>
#include <evmocap/io/bytes.hpp>

namespace evmocap::io::detail {
namespace {

/// Bounds-checked reading of one serialised message (ROS 1 or CDR, little-endian).
class MessageCursor {
 public:
  MessageCursor(std::span<const std::uint8_t> data, RosSerialization serialization,
                const std::string& label, std::optional<std::uint64_t> offset)
      : data_(data), serialization_(serialization), label_(label), offset_(offset) {
    if (serialization_ == RosSerialization::kCdr) {
      if (data_.size() < 4) fail("CDR message shorter than its encapsulation header");
      if (data_[1] == 0x00) fail("big-endian CDR is not supported");
      if (data_[0] != 0x00 || (data_[1] != 0x01 && data_[1] != 0x03)) {
        fail("unknown CDR encapsulation");
      }
      origin_ = 4;
      position_ = 4;
    }
  }

  template <typename T>
  T read() {
    align(sizeof(T));
    need(sizeof(T));
    T value{};
    std::memcpy(&value, data_.data() + position_, sizeof(T));  // little-endian host (x86, ARM)
    position_ += sizeof(T);
    return value;
  }

  std::string_view read_string() {
    const auto length = read<std::uint32_t>();
    need(length);
    std::string_view s(reinterpret_cast<const char*>(data_.data() + position_), length);
    position_ += length;
    if (serialization_ == RosSerialization::kCdr && !s.empty() && s.back() == '\0') {
      s.remove_suffix(1);  // CDR counts the terminating NUL
    }
    return s;
  }

  /// @param offset_in_file receives the offset of the bytes (in the file, or in the message).
  std::span<const std::uint8_t> read_byte_sequence(std::uint64_t& offset_in_file) {
    const auto length = read<std::uint32_t>();
    need(length);
    offset_in_file = offset_.value_or(0) + position_;
    const std::span<const std::uint8_t> bytes = data_.subspan(position_, length);
    position_ += length;
    return bytes;
  }

  void skip_header() {
    if (serialization_ == RosSerialization::kRos1) read<std::uint32_t>();  // seq
    read<std::uint32_t>();                                                 // stamp seconds
    read<std::uint32_t>();                                                 // stamp nanoseconds
    read_string();                                                         // frame_id
  }

  void align(std::size_t n) {
    if (serialization_ != RosSerialization::kCdr) return;
    const std::size_t misalignment = (position_ - origin_) % n;
    if (misalignment != 0) position_ += n - misalignment;
  }

  [[nodiscard]] std::size_t position() const { return position_; }
  [[nodiscard]] std::size_t remaining() const {
    return position_ >= data_.size() ? 0 : data_.size() - position_;
  }
  [[nodiscard]] std::span<const std::uint8_t> rest() const {
    return position_ >= data_.size() ? std::span<const std::uint8_t>() : data_.subspan(position_);
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw FormatError("malformed ROS message: " + what, label_, offset_);
  }

 private:
  void need(std::size_t n) const {
    if (position_ > data_.size() || data_.size() - position_ < n) fail("truncated");
  }

  std::span<const std::uint8_t> data_;
  RosSerialization serialization_;
  const std::string& label_;
  std::optional<std::uint64_t> offset_;
  std::size_t origin_{0};
  std::size_t position_{0};
};

std::uint16_t clamp_u16(std::uint32_t v) {
  return static_cast<std::uint16_t>(std::min(v, 65535u));
}

// libcaer_cmp word codes (event_camera_codecs).
enum CmpCode : std::uint32_t {
  kCmpTimeHigh = 0,
  kCmpTimeLow = 1,
  kCmpAddrX = 2,
  kCmpAddrY = 3,
  kCmpVectBaseY = 4,
  kCmpVect8 = 5,
  kCmpVect12 = 6,
};

}  // namespace

std::optional<RosEventType> ros_event_type(std::string_view type_name) {
  if (type_name == "event_camera_msgs/EventPacket" ||
      type_name == "event_camera_msgs/msg/EventPacket" ||
      type_name == "event_array_msgs/EventArray" ||
      type_name == "event_array_msgs/msg/EventArray") {
    return RosEventType::kEventPacket;
  }
  if (type_name == "dvs_msgs/EventArray" || type_name == "dvs_msgs/msg/EventArray" ||
      type_name == "prophesee_event_msgs/EventArray" ||
      type_name == "prophesee_event_msgs/msg/EventArray") {
    return RosEventType::kEventArray;
  }
  return std::nullopt;
}

RosEventDecoder::RosEventDecoder(RosEventType type, RosSerialization serialization,
                                 const ReaderOptions& options)
    : type_(type),
      serialization_(serialization),
      forced_geometry_(options.geometry),
      simd_(options.simd) {}

void RosEventDecoder::start(const RosMessage& message, FileInfo& info, ReadCounters& counters,
                            const std::string& label) {
  ++counters.packets;
  if (type_ == RosEventType::kEventPacket) {
    start_packet(message, info, label);
  } else {
    start_array(message, info, label);
  }
}

void RosEventDecoder::start_packet(const RosMessage& message, FileInfo& info,
                                   const std::string& label) {
  MessageCursor cursor(message.data, serialization_, label, message.file_offset);
  cursor.skip_header();
  const auto height = cursor.read<std::uint32_t>();
  const auto width = cursor.read<std::uint32_t>();
  cursor.read<std::uint64_t>();  // seq
  time_base_ns_ = cursor.read<std::uint64_t>();
  const std::string_view encoding = cursor.read_string();
  const auto big_endian = cursor.read<std::uint8_t>();
  payload_ = cursor.read_byte_sequence(payload_offset_);
  if (big_endian != 0) cursor.fail("big-endian event payloads are not supported");
  if (encoding_name_.empty()) {
    encoding_name_ = std::string(encoding);
    info.encoding = encoding_name_;
    if (!info.geometry) {
      info.geometry = forced_geometry_;
      if (!info.geometry && width > 0 && height > 0 && width <= 65535 && height <= 65535) {
        info.geometry = SensorGeometry{clamp_u16(width), clamp_u16(height)};
      }
    }
    limits_ = info.geometry.value_or(SensorGeometry{65535, 65535});
    if (encoding == "evt3") {
      encoding_ = Encoding::kEvt3;
      evt3_ = std::make_unique<Evt3Decoder>(limits_, 0, simd_);
    } else if (encoding == "libcaer") {
      encoding_ = Encoding::kLibcaer;
    } else if (encoding == "libcaer_cmp") {
      encoding_ = Encoding::kLibcaerCmp;
    } else {
      cursor.fail("unsupported event encoding '" + std::string(encoding) +
                  "' (supported: evt3, libcaer, libcaer_cmp)");
    }
  } else if (encoding != encoding_name_) {
    cursor.fail("the encoding changes from '" + encoding_name_ + "' to '" + std::string(encoding) +
                "' within the topic");
  }
  position_ = 0;
  pending_ = !payload_.empty();
  libcaer_high_ns_ = time_base_ns_;
  libcaer_last_low_ = 0;
  cmp_time_high_ = 0;
  cmp_time_low_ = 0;
}

void RosEventDecoder::start_array(const RosMessage& message, FileInfo& info,
                                  const std::string& label) {
  MessageCursor cursor(message.data, serialization_, label, message.file_offset);
  cursor.skip_header();
  const auto height = cursor.read<std::uint32_t>();
  const auto width = cursor.read<std::uint32_t>();
  array_count_ = cursor.read<std::uint32_t>();
  constexpr std::size_t kMinimumElementBytes = 13;  // packed ROS 1; CDR elements are larger
  if (array_count_ > cursor.remaining() / kMinimumElementBytes) {
    cursor.fail("event count exceeds the message");
  }
  if (!info.geometry) {
    info.geometry = forced_geometry_;
    if (!info.geometry && width > 0 && height > 0 && width <= 65535 && height <= 65535) {
      info.geometry = SensorGeometry{clamp_u16(width), clamp_u16(height)};
    }
  }
  if (info.encoding.empty()) info.encoding = "event array";
  limits_ = info.geometry.value_or(SensorGeometry{65535, 65535});
  encoding_ = Encoding::kArray;
  // Elements are decoded straight from the serialised bytes; keep the whole message.
  payload_ = message.data;
  position_ = cursor.position();
  payload_offset_ = message.file_offset.value_or(0);
  array_index_ = 0;
  pending_ = array_count_ > 0;
}

bool RosEventDecoder::decode(DecodeOutput& output, ReadCounters& counters, TimeGuard& guard,
                             const std::string& file) {
  if (!pending_) return true;
  bool done = false;
  switch (encoding_) {
    case Encoding::kEvt3: {
      if (guard.reorders()) {
        throw ConfigError("reorder_us",
                          "events cannot be put back in order in EVT 3.0 messages (" + file + ")");
      }
      DecodeContext ctx{output, counters, guard, file, payload_offset_ + position_};
      position_ += evt3_->decode(payload_.data() + position_, payload_.size() - position_, ctx);
      if (payload_.size() - position_ < Evt3Decoder::kWordBytes) {
        if (position_ < payload_.size()) ++counters.invalid_words;  // odd trailing byte
        done = true;
      }
      break;
    }
    case Encoding::kLibcaer:
      done = decode_libcaer(output, counters, guard, file);
      break;
    case Encoding::kLibcaerCmp:
      done = decode_libcaer_cmp(output, counters, guard, file);
      break;
    case Encoding::kArray:
      done = decode_array(output, counters, guard, file);
      break;
  }
  pending_ = !done;
  return done;
}

bool RosEventDecoder::decode_libcaer(DecodeOutput& output, ReadCounters& counters, TimeGuard& guard,
                                     const std::string& file) {
  constexpr std::size_t kRecord = 8;
  while (payload_.size() - position_ >= kRecord && output.room() > 0) {
    const std::uint8_t* r = payload_.data() + position_;
    const std::uint64_t offset = payload_offset_ + position_;
    position_ += kRecord;
    const std::uint32_t data = load_le32(r);
    const auto ts = static_cast<std::int32_t>(load_le32(r + 4));
    if (ts < 0) {
      ++counters.invalid_words;
      if (!counters.first_problem_offset) counters.first_problem_offset = offset;
      continue;
    }
    const auto low = static_cast<std::uint64_t>(ts);
    // A rollover is a fall of more than half the 31-bit range: a small step back is disorder.
    if (low + (std::uint64_t{1} << 30) < libcaer_last_low_)
      libcaer_high_ns_ += (std::uint64_t{1} << 31) * 1000u;
    libcaer_last_low_ = low;
    const std::uint32_t x = (data >> 17) & 0x7FFFu;
    const std::uint32_t y = (data >> 2) & 0x7FFFu;
    if (!limits_.contains(x, y)) {
      ++counters.events_outside_sensor;
      continue;
    }
    const auto t_us = static_cast<std::int64_t>((libcaer_high_ns_ + low * 1000u) / 1000u);
    *output.out++ =
        Event{guard.admit(t_us, counters, file, offset), static_cast<std::uint16_t>(x),
              static_cast<std::uint16_t>(y), static_cast<std::uint8_t>((data >> 1) & 1u)};
  }
  if (payload_.size() - position_ < kRecord) {
    if (position_ < payload_.size()) ++counters.invalid_words;
    return true;
  }
  return false;
}

bool RosEventDecoder::decode_libcaer_cmp(DecodeOutput& output, ReadCounters& counters,
                                         TimeGuard& guard, const std::string& file) {
  constexpr std::size_t kWord = 2;
  // Time words come in pairs (TIME_HIGH then TIME_LOW); the time is taken when an event needs
  // it, so that the intermediate combination of a new high part with the old low part is never
  // mistaken for a step backwards.
  std::int64_t t_us = 0;
  bool time_stale = true;
  const auto event_time = [&](std::uint64_t offset) {
    if (time_stale) {
      const auto t = static_cast<std::int64_t>(
          ((cmp_time_high_ | cmp_time_low_) * 1000u + time_base_ns_) / 1000u);
      t_us = guard.admit(t, counters, file, offset);
      time_stale = false;
    }
    return t_us;
  };
  while (payload_.size() - position_ >= kWord && output.room() >= 12) {
    const std::uint64_t offset = payload_offset_ + position_;
    const std::uint32_t w = load_le16(payload_.data() + position_);
    position_ += kWord;
    switch (w >> 12) {
      case kCmpTimeHigh:
        cmp_time_high_ = std::uint64_t{w & 0xFFFu} << 12;
        time_stale = true;
        break;
      case kCmpTimeLow:
        cmp_time_low_ = w & 0xFFFu;
        time_stale = true;
        break;
      case kCmpAddrX:
        cmp_x_ = w & 0x7FFu;
        break;
      case kCmpAddrY: {
        const std::uint32_t y = w & 0x7FFu;
        if (limits_.contains(cmp_x_, y)) {
          *output.out++ =
              Event{event_time(offset), static_cast<std::uint16_t>(cmp_x_),
                    static_cast<std::uint16_t>(y), static_cast<std::uint8_t>((w >> 11) & 1u)};
        } else {
          ++counters.events_outside_sensor;
        }
        break;
      }
      case kCmpVectBaseY:
        cmp_base_y_ = w & 0x7FFu;
        cmp_polarity_ = static_cast<std::uint8_t>((w >> 11) & 1u);
        break;
      case kCmpVect8:
      case kCmpVect12: {
        const std::uint32_t bits = (w >> 12) == kCmpVect8 ? 8 : 12;
        std::uint32_t mask = w & ((1u << bits) - 1u);
        if (mask != 0) event_time(offset);
        while (mask != 0) {
          const auto bit = static_cast<std::uint32_t>(std::countr_zero(mask));
          const std::uint32_t y = cmp_base_y_ + bit;
          if (limits_.contains(cmp_x_, y)) {
            *output.out++ = Event{t_us, static_cast<std::uint16_t>(cmp_x_),
                                  static_cast<std::uint16_t>(y), cmp_polarity_};
          } else {
            ++counters.events_outside_sensor;
          }
          mask &= mask - 1;
        }
        cmp_base_y_ += bits;
        break;
      }
      default:
        ++counters.invalid_words;
        if (!counters.first_problem_offset) counters.first_problem_offset = offset;
        break;
    }
  }
  if (payload_.size() - position_ < kWord) {
    if (position_ < payload_.size()) ++counters.invalid_words;
    return true;
  }
  return false;
}

bool RosEventDecoder::decode_array(DecodeOutput& output, ReadCounters& counters, TimeGuard& guard,
                                   const std::string& file) {
  // Elements {u16 x, u16 y, time ts, bool polarity}: 13 bytes packed in ROS 1; CDR aligns the
  // 32-bit time fields to 4 bytes from the start of the CDR body.
  const bool cdr = serialization_ == RosSerialization::kCdr;
  while (array_index_ < array_count_ && output.room() > 0) {
    std::size_t p = position_;
    if (cdr && (p - 4) % 2 != 0) ++p;
    const std::size_t x_at = p, y_at = p + 2;
    p += 4;
    if (cdr && (p - 4) % 4 != 0) p += 4 - (p - 4) % 4;
    const std::size_t sec_at = p, nsec_at = p + 4, pol_at = p + 8;
    p += 9;
    if (p > payload_.size()) {
      throw FormatError("malformed ROS message: truncated event array", file, payload_offset_);
    }
    position_ = p;
    ++array_index_;
    const std::uint32_t x = load_le16(payload_.data() + x_at);
    const std::uint32_t y = load_le16(payload_.data() + y_at);
    const std::uint32_t sec = load_le32(payload_.data() + sec_at);
    const std::uint32_t nsec = load_le32(payload_.data() + nsec_at);
    if (!limits_.contains(x, y)) {
      ++counters.events_outside_sensor;
      continue;
    }
    const std::int64_t t_us = std::int64_t{sec} * 1000000 + nsec / 1000;
    *output.out++ = Event{guard.admit(t_us, counters, file, payload_offset_ + x_at),
                          static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                          static_cast<std::uint8_t>(payload_[pol_at] != 0 ? kOn : kOff)};
  }
  return array_index_ >= array_count_;
}

}  // namespace evmocap::io::detail
