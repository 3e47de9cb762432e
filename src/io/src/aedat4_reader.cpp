// AEDAT 4.0 (DV): "#!AER-DAT4.0\r\n", a u32 length and an IOHeader FlatBuffer (compression,
// data table position, an XML description of the streams), then packets {i32 stream id,
// i32 size, size bytes}, each one LZ4/ZSTD frame (or raw) holding a size-prefixed FlatBuffer.

#include <aedat4_events_generated.h>
#include <aedat4_ioheader_generated.h>
#include <aedat4_triggers_generated.h>

#include <bit>
#if defined(__x86_64__)
#include <immintrin.h>
#endif
#include <cstddef>
#include <cstring>
#include <evmocap/core/error.hpp>
#include <evmocap/core/time.hpp>
#include <evmocap/io/bytes.hpp>
#include <exception>
#include <map>
#include <pugixml.hpp>
#include <string>
#include <utility>

#include "detail/compression.hpp"
#include "detail/decompress_ahead.hpp"
#include "detail/reader_base.hpp"
#include "detail/readers.hpp"
#include "detail/text_util.hpp"

namespace evmocap::io::detail {
namespace {

namespace fb = evmocap::io::aedat4;

constexpr std::string_view kMagic = "#!AER-DAT4.0\r\n";
constexpr std::uint32_t kMaxHeaderBytes = 16u << 20;
constexpr std::size_t kMaxPacketBytes = 64u << 20;  // the largest window a ByteReader keeps
// One packet decompressed: 8 M events, far beyond what DV writes (a few ms of events per packet).
// With kPacketsAhead + 1 packets in memory at once, a hostile file can make the reader hold at
// most 640 MiB.
constexpr std::size_t kMaxDecompressedBytes = 128u << 20;
constexpr std::size_t kPacketsAhead = 8;

#if defined(__x86_64__)
#define EVMOCAP_AVX512_TARGET __attribute__((target("avx512f,avx512bw")))

/// copy_if_clean on four elements per step: times checked against the previous element's by a
/// lane shift, x, y and on by masked compares on 16- and 8-bit lanes.
EVMOCAP_AVX512_TARGET bool copy_if_clean_avx512(const std::uint8_t* elements, std::size_t n,
                                                Event* out, std::int64_t& last,
                                                SensorGeometry limits) {
  const __m512i width = _mm512_set1_epi16(static_cast<short>(limits.width));
  const __m512i height = _mm512_set1_epi16(static_cast<short>(limits.height));
  const __m512i one = _mm512_set1_epi8(1);
  // Per event (8 u16 lanes): x is lane 4, y lane 5; on is byte 12 of 16.
  constexpr __mmask32 kX = 0x10101010u, kY = 0x20202020u;
  constexpr __mmask64 kOnByte = 0x1000100010001000ull;
  // Each event's time lane gets the previous event's time: lanes 0, 2, 4, 6 take lane 6 of the
  // previous step and lanes 0, 2, 4 of this one.
  const __m512i previous_index = _mm512_set_epi64(0, 12, 0, 10, 0, 8, 0, 6);
  __m512i before = _mm512_set1_epi64(last);
  std::uint64_t bad = 0;
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    const __m512i v = _mm512_loadu_si512(elements + 16 * i);
    _mm512_storeu_si512(out + i, v);
    const __m512i previous = _mm512_permutex2var_epi64(before, previous_index, v);
    bad |= _mm512_mask_cmplt_epi64_mask(0x55, v, previous);
    bad |= _mm512_mask_cmpge_epu16_mask(kX, v, width) | _mm512_mask_cmpge_epu16_mask(kY, v, height);
    bad |= _mm512_mask_cmpgt_epu8_mask(kOnByte, v, one);
    before = v;
  }
  std::int64_t t_last =
      i > 0 ? static_cast<std::int64_t>(load_le64(elements + 16 * (i - 4) + 48)) : last;
  for (; i < n; ++i) {
    const std::uint8_t* e = elements + i * sizeof(Event);
    const auto t = static_cast<std::int64_t>(load_le64(e));
    bad |= static_cast<std::uint64_t>(t < t_last) |
           static_cast<std::uint64_t>(load_le16(e + 8) >= limits.width) |
           static_cast<std::uint64_t>(load_le16(e + 10) >= limits.height) |
           static_cast<std::uint64_t>(e[12] > 1);
    std::memcpy(out + i, e, sizeof(Event));
    t_last = t;
  }
  // Times never go down, so the first and the last bound them all.
  if (bad != 0 || !is_representable_time(t_last) ||
      (n > 0 && !is_representable_time(static_cast<std::int64_t>(load_le64(elements))))) {
    return false;
  }
  last = t_last;
  return true;
}
#endif

/// Copies `n` elements (the layout of evmocap::Event) to `out` when all of them are in time
/// order from `last`, on the sensor and with on in {0, 1}, and moves `last` to the newest time.
/// @return false, with `out` holding scratch and `last` unchanged, when any is not.
bool copy_if_clean(const std::uint8_t* elements, std::size_t n, Event* out, std::int64_t& last,
                   SensorGeometry limits) {
#if defined(__x86_64__)
  static const bool avx512 = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw");
  }();
  if (avx512) return copy_if_clean_avx512(elements, n, out, last, limits);
#endif
  std::int64_t t_last = last;
  std::uint32_t clean = 1;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* e = elements + i * sizeof(Event);
    const auto t = static_cast<std::int64_t>(load_le64(e));
    clean &= static_cast<std::uint32_t>(t >= t_last) &
             static_cast<std::uint32_t>(is_representable_time(t)) &
             static_cast<std::uint32_t>(load_le16(e + 8) < limits.width) &
             static_cast<std::uint32_t>(load_le16(e + 10) < limits.height) &
             static_cast<std::uint32_t>(e[12] <= 1);
    t_last = t;
  }
  if (clean == 0) return false;
  std::memcpy(out, elements, n * sizeof(Event));
  last = t_last;
  return true;
}

struct StreamDescription {
  std::string type;  // EVTS, FRME, IMUS, TRIG, ...
  std::optional<SensorGeometry> geometry;
  std::string source;
  std::optional<std::int64_t> ts_offset_us;
};

/// Reads the stream list from the IOHeader's XML description.
std::map<std::int32_t, StreamDescription> parse_info_node(const std::string& xml,
                                                          const ByteReader& bytes,
                                                          std::uint64_t offset) {
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_buffer(xml.data(), xml.size());
  if (!parsed) {
    bytes.fail(
        std::string("invalid AEDAT 4 stream description (XML: ") + parsed.description() + ")",
        offset);
  }
  std::map<std::int32_t, StreamDescription> streams;
  const pugi::xml_node out_info = doc.select_node("//node[@name='outInfo']").node();
  for (const pugi::xml_node stream : out_info.children("node")) {
    const auto id = parse_int(stream.attribute("name").value());
    if (!id || *id < 0 || *id > 0x7FFFFFFF) continue;
    StreamDescription d;
    std::optional<std::uint32_t> width, height;
    const auto read_attrs = [&](const pugi::xml_node node) {
      for (const pugi::xml_node attr : node.children("attr")) {
        const std::string key = attr.attribute("key").value();
        const std::string value = attr.text().get();
        if (key == "typeIdentifier") d.type = value;
        if (key == "sizeX") width = parse_uint(value);
        if (key == "sizeY") height = parse_uint(value);
        if (key == "source") d.source = value;
        if (key == "tsOffset") d.ts_offset_us = parse_int(value);
      }
    };
    read_attrs(stream);
    for (const pugi::xml_node child : stream.children("node")) read_attrs(child);
    if (width && height) d.geometry = checked_geometry(*width, *height, bytes, offset);
    streams.emplace(static_cast<std::int32_t>(*id), std::move(d));
  }
  return streams;
}

class Aedat4Reader final : public ReaderBase {
 public:
  Aedat4Reader(ByteReader bytes, const ReaderOptions& options)
      : ReaderBase(std::move(bytes), options, FileFormat::kAedat4) {
    parse_header();
  }

  std::optional<EventBatchView> next() override {
    DecodeOutput output = begin_batch();
    while (output.room() > 0) {
      if (pending_index_ < pending_count_) {
        copy_pending(output);
        continue;
      }
      if (!packets_left()) break;
      if (ahead_) {
        take_packet_ahead(output);
      } else {
        read_packet(output);
      }
    }
    return end_batch(output, pending_index_ >= pending_count_ && !packets_left());
  }

 private:
  void parse_header() {
    std::uint8_t magic[kMagic.size()];
    bytes_.read_exact(magic, sizeof magic, "AEDAT 4 version line");
    if (std::string_view(reinterpret_cast<const char*>(magic), sizeof magic) != kMagic) {
      bytes_.fail("not an AEDAT 4.0 file (bad version line)", 0);
    }
    const std::uint64_t length_offset = bytes_.offset();
    const auto length = bytes_.read_le<std::uint32_t>("AEDAT 4 header length");
    if (length == 0 || length > kMaxHeaderBytes) {
      bytes_.fail("invalid AEDAT 4 header length " + std::to_string(length), length_offset);
    }
    // The length is the size prefix of the FlatBuffer: DV aligns the header's fields relative to
    // it, so verify and read the buffer with the prefix in place.
    std::vector<std::uint8_t> header(length + 4u);
    store_le32(header.data(), length);
    const std::uint64_t header_offset = bytes_.offset();
    bytes_.read_exact(header.data() + 4, length, "AEDAT 4 header");
    flatbuffers::Verifier verifier(header.data(), header.size());
    if (!verifier.VerifySizePrefixedBuffer<fb::IOHeader>(nullptr)) {
      bytes_.fail("corrupt AEDAT 4 header (FlatBuffer does not verify)", header_offset);
    }
    const fb::IOHeader* io = flatbuffers::GetSizePrefixedRoot<fb::IOHeader>(header.data());
    compression_ = io->compression();
    if (compression_ < fb::CompressionType::None || compression_ > fb::CompressionType::ZstdHigh) {
      bytes_.fail("unknown AEDAT 4 compression " + std::to_string(static_cast<int>(compression_)),
                  header_offset);
    }
    table_position_ = io->data_table_position() > 0 &&
                              static_cast<std::uint64_t>(io->data_table_position()) <= bytes_.size()
                          ? static_cast<std::uint64_t>(io->data_table_position())
                          : 0;
    const std::string xml = io->info_node() ? io->info_node()->str() : std::string();
    streams_ = parse_info_node(xml, bytes_, header_offset);
    info_.header.emplace_back("compression", fb::EnumNameCompressionType(compression_));
    std::optional<Decompressor::Codec> codec;
    if (compression_ == fb::CompressionType::Lz4 || compression_ == fb::CompressionType::Lz4High) {
      codec = Decompressor::Codec::kLz4Frame;
    } else if (compression_ == fb::CompressionType::Zstd ||
               compression_ == fb::CompressionType::ZstdHigh) {
      codec = Decompressor::Codec::kZstd;
    }
    if (codec && options_.decompress_ahead) {
      ahead_.emplace(*codec, kPacketsAhead, kMaxDecompressedBytes, true);
    } else if (codec) {
      decompressor_.emplace(*codec);
    }
    for (const auto& [id, stream] : streams_) {
      info_.header.emplace_back("stream " + std::to_string(id), stream.type + " " + stream.source);
      if (stream.type == "EVTS" && events_stream_ < 0) {
        events_stream_ = id;
        info_.camera = stream.source;
        info_.start_time_us = stream.ts_offset_us;
        set_geometry(stream.geometry);
      }
    }
    if (events_stream_ < 0) set_geometry(std::nullopt);
    limits_ = limits_or(SensorGeometry{32768, 32768});
  }

  [[nodiscard]] bool at_packets_end() const {
    return bytes_.at_end() || (table_position_ > 0 && bytes_.offset() >= table_position_);
  }
  [[nodiscard]] bool packets_left() const {
    return !at_packets_end() || (ahead_ && (!ahead_->empty() || deferred_error_));
  }

  /// Reads the next packet's header. Packets of other streams are counted and skipped.
  /// @return the stored (compressed) bytes of an event or trigger packet, valid until the
  /// reader's window moves, or nothing for a skipped packet.
  std::optional<std::span<const std::uint8_t>> read_packet_header(std::int32_t& stream_id,
                                                                  std::uint64_t& at) {
    at = bytes_.offset();
    std::uint8_t header[8];
    bytes_.read_exact(header, sizeof header, "AEDAT 4 packet header");
    stream_id = static_cast<std::int32_t>(load_le32(header));
    const auto size = static_cast<std::int32_t>(load_le32(header + 4));
    if (size <= 0 || static_cast<std::size_t>(size) > kMaxPacketBytes) {
      bytes_.fail("invalid AEDAT 4 packet size " + std::to_string(size), at);
    }
    const auto it = streams_.find(stream_id);
    const std::string type = it == streams_.end() ? std::string() : it->second.type;
    if (stream_id != events_stream_ && type != "TRIG") {
      if (type == "FRME")
        ++counters_.frame_packets;
      else if (type == "IMUS")
        ++counters_.imu_packets;
      else
        ++counters_.other_packets;
      bytes_.skip(static_cast<std::uint64_t>(size), "AEDAT 4 packet");
      return std::nullopt;
    }
    const std::span<const std::uint8_t> stored = bytes_.peek(static_cast<std::size_t>(size));
    if (stored.size() < static_cast<std::size_t>(size)) bytes_.fail("truncated AEDAT 4 packet", at);
    return stored;
  }

  void read_packet(DecodeOutput& output) {
    std::int32_t stream_id = 0;
    std::uint64_t at = 0;
    const auto stored = read_packet_header(stream_id, at);
    if (!stored) return;
    // Decompressed straight from the reader's window (no copy when reading from memory). An
    // uncompressed packet is copied, because its events stay pending after the window moves.
    const std::span<const std::uint8_t> content = decompress(*stored, at);
    bytes_.consume(stored->size());
    use_packet(stream_id, content, at, output);
  }

  /// Queues packets until the queue is full or the file ends. An error in the file is kept and
  /// raised once the packets before it have been handed out, as without the queue.
  void fill_ahead() {
    while (!deferred_error_ && !at_packets_end() && ahead_->has_room()) {
      try {
        std::int32_t stream_id = 0;
        std::uint64_t at = 0;
        const auto stored = read_packet_header(stream_id, at);
        if (!stored) continue;
        ahead_->push(*stored, stream_id, at);
        bytes_.consume(stored->size());
      } catch (...) {
        deferred_error_ = std::current_exception();
      }
    }
  }

  void take_packet_ahead(DecodeOutput& output) {
    fill_ahead();
    if (ahead_->empty()) {
      if (deferred_error_) std::rethrow_exception(std::exchange(deferred_error_, nullptr));
      return;
    }
    const DecompressAhead::Packet packet = ahead_->pop();
    if (!packet.failure.empty()) bytes_.fail("AEDAT 4 packet: " + packet.failure, packet.offset);
    use_packet(packet.tag, packet.content, packet.offset, output);
    fill_ahead();  // the helper decompresses while these events are handed out
  }

  /// Takes the decompressed content of an event or trigger packet.
  void use_packet(std::int32_t stream_id, std::span<const std::uint8_t> content, std::uint64_t at,
                  DecodeOutput& output) {
    if (content.size() < 8) bytes_.fail("AEDAT 4 packet too short", at);
    const std::uint32_t prefixed = load_le32(content.data());
    if (prefixed > content.size() - 4)
      bytes_.fail("AEDAT 4 packet size prefix exceeds the packet", at);
    flatbuffers::Verifier verifier(content.data(), content.size());
    if (stream_id == events_stream_) {
      if (!verifier.VerifySizePrefixedBuffer<fb::EventPacket>(nullptr)) {
        bytes_.fail("corrupt AEDAT 4 event packet (FlatBuffer does not verify)", at);
      }
      ++counters_.packets;
      const auto* elements =
          flatbuffers::GetSizePrefixedRoot<fb::EventPacket>(content.data())->elements();
      // The verifier checks the vector's 4-byte alignment only, not the 8 bytes its structs need:
      // read the elements as bytes.
      pending_ = elements == nullptr ? nullptr : elements->Data();
      pending_count_ = elements == nullptr ? 0 : elements->size();
      pending_index_ = 0;
      pending_offset_ = at;
      return;
    }
    if (!verifier.VerifySizePrefixedBuffer<fb::TriggerPacket>(nullptr)) {
      bytes_.fail("corrupt AEDAT 4 trigger packet (FlatBuffer does not verify)", at);
    }
    ++counters_.trigger_packets;
    const auto* triggers =
        flatbuffers::GetSizePrefixedRoot<fb::TriggerPacket>(content.data())->elements();
    if (triggers == nullptr) return;
    for (const fb::Trigger* trigger : *triggers) {
      // External inputs only; frame and exposure markers of the APS are not sync triggers.
      const fb::TriggerSource source = trigger->type();
      std::uint8_t channel = 0, value = 1;
      switch (source) {
        case fb::TriggerSource::ExternalSignalRisingEdge:
        case fb::TriggerSource::ExternalSignalPulse:
          break;
        case fb::TriggerSource::ExternalSignalFallingEdge:
          value = 0;
          break;
        case fb::TriggerSource::ExternalGeneratorRisingEdge:
          channel = 1;
          break;
        case fb::TriggerSource::ExternalGeneratorFallingEdge:
          channel = 1;
          value = 0;
          break;
        default:
          continue;
      }
      if (!is_representable_time(trigger->timestamp())) {
        bytes_.fail(
            "AEDAT 4 trigger time " + std::to_string(trigger->timestamp()) + " us is out of range",
            at);
      }
      output.triggers->push_back(Trigger{trigger->timestamp(), channel, value});
    }
  }

  std::span<const std::uint8_t> decompress(std::span<const std::uint8_t> stored, std::uint64_t at) {
    if (!decompressor_) {
      packet_.assign(stored.begin(), stored.end());
      return packet_;
    }
    try {
      return decompressor_->decompress(stored, 0, kMaxDecompressedBytes);
    } catch (const DecompressionFailure& failure) {
      bytes_.fail("AEDAT 4 packet: " + failure.what, at);
    }
  }

  void copy_pending(DecodeOutput& output) {
    // Element layout (16 bytes, little-endian): i64 t, i16 x, i16 y, u8 on, 3 padding bytes:
    // the layout of evmocap::Event. A run of elements that are in time order, on the sensor and
    // with on in {0, 1} is copied as it is; anything else goes event by event.
    static_assert(sizeof(fb::Event) == sizeof(Event) && offsetof(Event, polarity) == 12);
    static_assert(std::endian::native == std::endian::little);
    const std::size_t n = std::min<std::size_t>(output.room(), pending_count_ - pending_index_);
    const std::uint8_t* elements = pending_ + pending_index_ * sizeof(Event);
    std::int64_t last = guard_.last_t_us();
    if (copy_if_clean(elements, n, output.out, last, limits_)) {
      output.out += n;
      if (n > 0) guard_.set_last_t_us(last);
      pending_index_ += n;
      return;
    }
    Event* out = output.out;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t* e = elements + i * sizeof(Event);
      const auto t = static_cast<std::int64_t>(load_le64(e));
      const std::uint32_t x = load_le16(e + 8), y = load_le16(e + 10);  // negative int16 → >= 32768
      if (!is_representable_time(t)) {
        bytes_.fail("AEDAT 4 event time " + std::to_string(t) + " us is out of range",
                    pending_offset_);
      }
      if (!limits_.contains(x, y)) {
        ++counters_.events_outside_sensor;
        note_problem(pending_offset_);
        continue;
      }
      *out++ = Event{guard_.admit(t, counters_, bytes_.name(), pending_offset_),
                     static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                     static_cast<std::uint8_t>(e[12] != 0 ? kOn : kOff)};
    }
    output.out = out;
    pending_index_ += n;
  }

  fb::CompressionType compression_{fb::CompressionType::None};
  std::uint64_t table_position_{0};
  std::map<std::int32_t, StreamDescription> streams_;
  std::int32_t events_stream_{-1};
  SensorGeometry limits_{};
  std::vector<std::uint8_t> packet_;
  std::optional<Decompressor> decompressor_;
  std::optional<DecompressAhead> ahead_;  // instead of decompressor_ with decompress_ahead
  std::exception_ptr deferred_error_;     // an error met while queueing packets ahead
  const std::uint8_t* pending_{nullptr};  // elements of the current event packet
  std::size_t pending_count_{0};
  std::size_t pending_index_{0};
  std::uint64_t pending_offset_{0};
};

}  // namespace

std::unique_ptr<EventReader> open_aedat4_reader(ByteReader bytes, const ReaderOptions& options) {
  return std::make_unique<Aedat4Reader>(std::move(bytes), options);
}

}  // namespace evmocap::io::detail
