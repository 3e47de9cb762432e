// AEDAT 3.1 (cAER / DV legacy): '#' header lines up to "#!END-HEADER", then packets of a
// 28-byte little-endian header and eventCapacity x eventSize bytes of events.

#include <evmocap/core/error.hpp>
#include <evmocap/io/bytes.hpp>
#include <string>

#include "detail/aedat2_layout.hpp"
#include "detail/reader_base.hpp"
#include "detail/readers.hpp"
#include "detail/text_util.hpp"

namespace evmocap::io::detail {
namespace {

constexpr std::size_t kPacketHeaderBytes = 28;
constexpr std::size_t kMaxHeaderLine = 1 << 20;
constexpr std::int16_t kSpecialType = 0;
constexpr std::int16_t kPolarityType = 1;
constexpr std::uint32_t kMaxEventSize = 1 << 20;

// libcaer special event types.
constexpr std::uint32_t kTimestampReset = 1;

/// Trigger channel and edge of a libcaer special event type, if it is an external input.
std::optional<std::pair<std::uint8_t, std::uint8_t>> special_trigger(std::uint32_t type) {
  switch (type) {
    case 2:
      return std::pair<std::uint8_t, std::uint8_t>{0, 1};  // input rising edge
    case 3:
      return std::pair<std::uint8_t, std::uint8_t>{0, 0};  // input falling edge
    case 4:
      return std::pair<std::uint8_t, std::uint8_t>{0, 1};  // input pulse
    case 6:
      return std::pair<std::uint8_t, std::uint8_t>{1, 1};
    case 7:
      return std::pair<std::uint8_t, std::uint8_t>{1, 0};
    case 8:
      return std::pair<std::uint8_t, std::uint8_t>{1, 1};
    case 9:
      return std::pair<std::uint8_t, std::uint8_t>{2, 1};
    case 10:
      return std::pair<std::uint8_t, std::uint8_t>{2, 0};
    case 11:
      return std::pair<std::uint8_t, std::uint8_t>{2, 1};
    case 12:
      return std::pair<std::uint8_t, std::uint8_t>{3, 1};  // generator rising edge
    case 13:
      return std::pair<std::uint8_t, std::uint8_t>{3, 0};
    default:
      return std::nullopt;
  }
}

class Aedat3Reader final : public ReaderBase {
 public:
  Aedat3Reader(ByteReader bytes, const ReaderOptions& options)
      : ReaderBase(std::move(bytes), options, FileFormat::kAedat3) {
    parse_header();
  }

  std::optional<EventBatchView> next() override {
    DecodeOutput output = begin_batch();
    while (output.room() > 0) {
      if (events_left_ == 0) {
        if (padding_left_ > 0) {
          bytes_.skip(padding_left_, "AEDAT 3 packet");
          padding_left_ = 0;
        }
        if (bytes_.at_end()) break;
        read_packet_header();
        continue;
      }
      std::span<const std::uint8_t> window = bytes_.peek_some();
      if (window.size() < event_size_) window = bytes_.peek(event_size_);
      if (window.size() < event_size_) bytes_.fail("truncated AEDAT 3 packet");
      const std::size_t n =
          std::min<std::size_t>({window.size() / event_size_, events_left_, output.room()});
      const std::uint64_t base = bytes_.offset();
      for (std::size_t i = 0; i < n; ++i) {
        const std::uint8_t* e = window.data() + i * event_size_;
        decode_event(load_le32(e), static_cast<std::int32_t>(load_le32(e + ts_offset_)),
                     base + i * event_size_, output);
      }
      bytes_.consume(n * event_size_);
      events_left_ -= n;
    }
    return end_batch(output, bytes_.at_end() && events_left_ == 0);
  }

 private:
  void decode_event(std::uint32_t data, std::int32_t ts, std::uint64_t offset,
                    DecodeOutput& output) {
    if ((data & 1u) == 0) return;  // invalid (filtered) event
    std::int64_t t = (overflow_ << 31) + (ts < 0 ? 0 : ts) + rebase_us_;
    if (type_ == kSpecialType) {
      const std::uint32_t special = (data >> 1) & 0x7Fu;
      if (special == kTimestampReset) {
        ++counters_.timestamp_resets;
        reset_pending_ = true;
        return;
      }
      if (const auto trigger = special_trigger(special)) {
        t = admit(t, offset);
        output.triggers->push_back(Trigger{t, trigger->first, trigger->second});
      }
      return;
    }
    const std::uint32_t x = (data >> 17) & 0x7FFFu;
    std::uint32_t y = (data >> 2) & 0x7FFFu;
    if (!limits_.contains(x, y)) {
      ++counters_.events_outside_sensor;
      note_problem(offset);
      return;
    }
    if (lower_left_origin_) y = limits_.height - 1u - y;
    *output.out++ =
        Event{admit(t, offset), static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
              static_cast<std::uint8_t>((data >> 1) & 1u)};
  }

  std::int64_t admit(std::int64_t t, std::uint64_t offset) {
    if (reset_pending_ || guard_.is_large_backward_step(t)) {
      // After a timestamp reset the device counts from zero again: continue where time was.
      if (guard_.started() && t < guard_.last_t_us()) {
        rebase_us_ += guard_.last_t_us() - t;
        t = guard_.last_t_us();
      }
      if (!reset_pending_) ++counters_.timestamp_resets;
      reset_pending_ = false;
      note_problem(offset);
    }
    return guard_.admit(t, counters_, bytes_.name(), offset);
  }

  void read_packet_header() {
    const std::uint64_t at = bytes_.offset();
    std::uint8_t h[kPacketHeaderBytes];
    bytes_.read_exact(h, kPacketHeaderBytes, "AEDAT 3 packet header");
    type_ = static_cast<std::int16_t>(load_le16(h));
    const auto event_size = static_cast<std::int32_t>(load_le32(h + 4));
    const auto ts_offset = static_cast<std::int32_t>(load_le32(h + 8));
    const auto overflow = static_cast<std::int32_t>(load_le32(h + 12));
    const auto capacity = static_cast<std::int32_t>(load_le32(h + 16));
    const auto number = static_cast<std::int32_t>(load_le32(h + 20));
    if (event_size <= 0 || static_cast<std::uint32_t>(event_size) > kMaxEventSize || capacity < 0 ||
        number < 0 || number > capacity || overflow < 0) {
      bytes_.fail("invalid AEDAT 3 packet header (size " + std::to_string(event_size) +
                      ", capacity " + std::to_string(capacity) + ", number " +
                      std::to_string(number) + ")",
                  at);
    }
    const std::uint64_t payload =
        static_cast<std::uint64_t>(capacity) * static_cast<std::uint64_t>(event_size);
    if (payload > bytes_.remaining()) {
      bytes_.fail("truncated AEDAT 3 packet: needs " + std::to_string(payload) + " bytes, " +
                      std::to_string(bytes_.remaining()) + " left",
                  at);
    }
    if (type_ != kPolarityType && type_ != kSpecialType) {
      ++counters_.other_packets;
      bytes_.skip(payload, "AEDAT 3 packet");
      return;
    }
    if (ts_offset < 0 || ts_offset + 4 > event_size || event_size < 8) {
      bytes_.fail("invalid AEDAT 3 event layout (size " + std::to_string(event_size) +
                      ", timestamp offset " + std::to_string(ts_offset) + ")",
                  at);
    }
    if (type_ == kPolarityType) ++counters_.packets;
    event_size_ = static_cast<std::size_t>(event_size);
    ts_offset_ = static_cast<std::size_t>(ts_offset);
    overflow_ = overflow;
    events_left_ = static_cast<std::size_t>(number);
    padding_left_ = static_cast<std::uint64_t>(capacity - number) * event_size_;
  }

  void parse_header() {
    bool ended = false;
    while (!bytes_.at_end() && !ended) {
      const auto first = bytes_.peek(1);
      if (first.empty() || first[0] != '#') break;
      const std::string line = bytes_.read_line(kMaxHeaderLine, "AEDAT 3 header line");
      const std::string_view text = trim(std::string_view(line).substr(1));
      if (text == "!END-HEADER") {
        ended = true;
      } else if (text.starts_with("!AER-DAT")) {
        info_.header.emplace_back("version", std::string(text.substr(1)));
        lower_left_origin_ = text.starts_with("!AER-DAT3.0");
      } else if (text.starts_with("Source ")) {
        const std::size_t colon = text.find(':');
        const std::string device(colon == std::string_view::npos ? ""
                                                                 : trim(text.substr(colon + 1)));
        info_.header.emplace_back(std::string(text.substr(0, colon)), device);
        if (info_.camera.empty()) {
          info_.camera = device;
          source_geometry_ = inivation_geometry(device);
        }
      } else if (text.starts_with("Start-Time:")) {
        info_.recording_date = std::string(trim(text.substr(11)));
      } else if (text.starts_with("Format:")) {
        const std::string format(trim(text.substr(7)));
        info_.header.emplace_back("Format", format);
        if (format != "RAW") bytes_.fail("unsupported AEDAT 3 format '" + format + "' (only RAW)");
      }
    }
    set_geometry(source_geometry_);
    limits_ = limits_or(SensorGeometry{32768, 32768});
    if (lower_left_origin_ && !info_.geometry) {
      bytes_.fail("AEDAT 3.0 counts rows from the bottom; the sensor size is needed (--geometry)");
    }
  }

  SensorGeometry limits_{};
  std::optional<SensorGeometry> source_geometry_{};
  bool lower_left_origin_{false};
  std::int16_t type_{0};
  std::size_t event_size_{8};
  std::size_t ts_offset_{4};
  std::int64_t overflow_{0};
  std::size_t events_left_{0};
  std::uint64_t padding_left_{0};
  std::int64_t rebase_us_{0};
  bool reset_pending_{false};
};

}  // namespace

std::unique_ptr<EventReader> open_aedat3_reader(ByteReader bytes, const ReaderOptions& options) {
  return std::make_unique<Aedat3Reader>(std::move(bytes), options);
}

}  // namespace evmocap::io::detail
