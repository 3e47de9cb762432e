// MCAP (ROS 2 storage): magic "\x89MCAP0\r\n", then records {u8 opcode, u64 length, content}.
// Schemas and channels name the topics; messages sit at top level or inside (zstd/lz4) chunks.

#include <evmocap/core/error.hpp>
#include <evmocap/io/bytes.hpp>
#include <map>
#include <string>

#include "detail/compression.hpp"
#include "detail/readers.hpp"
#include "detail/ros_reader_base.hpp"

namespace evmocap::io::detail {
namespace {

constexpr std::string_view kMagic = "\x89MCAP0\r\n";
constexpr std::uint64_t kMaxRecordBytes = 1ull << 30;

enum Opcode : std::uint8_t {
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kDataEnd = 0x0F,
};

/// Bounds-checked little-endian reading inside one record.
class RecordCursor {
 public:
  RecordCursor(std::span<const std::uint8_t> data, const ByteReader& file, std::uint64_t offset)
      : data_(data), file_(file), offset_(offset) {}
  template <typename T>
  T number() {
    need(sizeof(T));
    T v{};
    for (std::size_t i = sizeof(T); i-- > 0;) {
      v = static_cast<T>(static_cast<std::uint64_t>(v) << 8 | data_[position_ + i]);
    }
    position_ += sizeof(T);
    return v;
  }
  std::string_view string() {
    const auto length = number<std::uint32_t>();
    need(length);
    const std::string_view s(reinterpret_cast<const char*>(data_.data() + position_), length);
    position_ += length;
    return s;
  }
  std::span<const std::uint8_t> bytes(std::uint64_t length) {
    need(length);
    const auto b = data_.subspan(position_, static_cast<std::size_t>(length));
    position_ += static_cast<std::size_t>(length);
    return b;
  }
  void skip(std::uint64_t length) { bytes(length); }
  [[nodiscard]] std::span<const std::uint8_t> rest() const { return data_.subspan(position_); }
  [[noreturn]] void fail(const std::string& what) const { file_.fail("MCAP: " + what, offset_); }

 private:
  void need(std::uint64_t n) const {
    if (n > data_.size() - position_) fail("truncated record");
  }
  std::span<const std::uint8_t> data_;
  const ByteReader& file_;
  std::uint64_t offset_;
  std::size_t position_{0};
};

class McapReader final : public RosReaderBase {
 public:
  McapReader(ByteReader bytes, const ReaderOptions& options)
      : RosReaderBase(std::move(bytes), options, FileFormat::kRosbag2Mcap) {
    char magic[kMagic.size()];
    bytes_.read_exact(magic, sizeof magic, "MCAP magic");
    if (std::string_view(magic, sizeof magic) != kMagic)
      bytes_.fail("not an MCAP file (bad magic)", 0);
    set_geometry(std::nullopt);
  }

 private:
  bool next_message(RosMessage& message) override {
    while (true) {
      if (chunk_position_ < chunk_.size()) {
        const std::span<const std::uint8_t> rest = chunk_.subspan(chunk_position_);
        if (rest.size() < 9) bytes_.fail("MCAP: truncated record in chunk", chunk_offset_);
        const std::uint8_t opcode = rest[0];
        const std::uint64_t length = load_le64(rest.data() + 1);
        if (length > rest.size() - 9) bytes_.fail("MCAP: record exceeds its chunk", chunk_offset_);
        chunk_position_ += 9 + static_cast<std::size_t>(length);
        if (handle(opcode, rest.subspan(9, static_cast<std::size_t>(length)), chunk_offset_,
                   message)) {
          return true;
        }
        continue;
      }
      if (done_ || bytes_.remaining() < 9) return false;  // the closing magic follows the footer
      const std::uint64_t at = bytes_.offset();
      std::uint8_t head[9];
      bytes_.read_exact(head, sizeof head, "MCAP record");
      const std::uint64_t length = load_le64(head + 1);
      if (length > kMaxRecordBytes || length > bytes_.remaining()) {
        bytes_.fail("MCAP: invalid record length " + std::to_string(length), at);
      }
      const std::uint8_t opcode = head[0];
      if (opcode == kDataEnd || opcode == kFooter) {
        done_ = true;  // the summary section repeats schemas and channels; nothing new to read
        return false;
      }
      if (opcode != kSchema && opcode != kChannel && opcode != kMessage && opcode != kChunk) {
        bytes_.skip(length, "MCAP record");
        continue;
      }
      std::vector<std::uint8_t>& target = opcode == kChunk ? chunk_record_ : record_;
      target.resize(static_cast<std::size_t>(length));
      bytes_.read_exact(target.data(), target.size(), "MCAP record");
      if (opcode == kChunk) {
        load_chunk(at);
        continue;
      }
      if (handle(opcode, record_, at, message)) return true;
    }
  }

  void load_chunk(std::uint64_t at) {
    RecordCursor cursor(chunk_record_, bytes_, at);
    cursor.number<std::uint64_t>();  // message start time
    cursor.number<std::uint64_t>();  // message end time
    const auto uncompressed_size = cursor.number<std::uint64_t>();
    cursor.number<std::uint32_t>();  // crc
    const std::string compression(cursor.string());
    const auto records_length = cursor.number<std::uint64_t>();
    const std::span<const std::uint8_t> records = cursor.bytes(records_length);
    if (uncompressed_size > kMaxRecordBytes) cursor.fail("chunk too large");
    chunk_offset_ = at;
    chunk_position_ = 0;
    if (compression.empty()) {
      chunk_ = records;  // a view into record_, which stays until the next chunk
    } else {
      const std::optional<Decompressor::Codec> codec = codec_from_name(compression);
      if (!codec || *codec == Decompressor::Codec::kBzip2) {
        cursor.fail("unsupported chunk compression '" + compression + "'");
      }
      try {
        chunk_ =
            decompressors_.decompress(*codec, records, static_cast<std::size_t>(uncompressed_size),
                                      static_cast<std::size_t>(uncompressed_size));
      } catch (const DecompressionFailure& failure) {
        cursor.fail("chunk: " + failure.what);
      }
    }
    if (chunk_.size() != uncompressed_size) cursor.fail("chunk decompresses to the wrong size");
  }

  bool handle(std::uint8_t opcode, std::span<const std::uint8_t> content, std::uint64_t at,
              RosMessage& message) {
    RecordCursor cursor(content, bytes_, at);
    if (opcode == kSchema) {
      const auto id = cursor.number<std::uint16_t>();
      schemas_[id] = std::string(cursor.string());
      return false;
    }
    if (opcode == kChannel) {
      const auto id = cursor.number<std::uint16_t>();
      const auto schema_id = cursor.number<std::uint16_t>();
      const std::string topic(cursor.string());
      const std::string encoding(cursor.string());
      const auto schema = schemas_.find(schema_id);
      const std::string type = schema == schemas_.end() ? std::string() : schema->second;
      if (!selected_channel_) {
        const auto serialization =
            encoding == "ros1" ? RosSerialization::kRos1 : RosSerialization::kCdr;
        if ((encoding == "cdr" || encoding == "ros1") && offer_topic(topic, type, serialization)) {
          selected_channel_ = id;
        }
      }
      return false;
    }
    if (opcode == kMessage) {
      const auto channel = cursor.number<std::uint16_t>();
      if (!selected_channel_ || channel != *selected_channel_) return false;
      cursor.number<std::uint32_t>();  // sequence
      cursor.number<std::uint64_t>();  // log time
      cursor.number<std::uint64_t>();  // publish time
      message.data = cursor.rest();
      message.file_offset = at;
      return true;
    }
    return false;
  }

  std::vector<std::uint8_t> record_;
  std::vector<std::uint8_t> chunk_record_;  // the chunk as stored
  std::span<const std::uint8_t> chunk_;     // its records: chunk_record_ or a decompressor's buffer
  DecompressorSet decompressors_;
  std::size_t chunk_position_{0};
  std::uint64_t chunk_offset_{0};
  std::map<std::uint16_t, std::string> schemas_;
  std::optional<std::uint16_t> selected_channel_;
  bool done_{false};
};

}  // namespace

std::unique_ptr<EventReader> open_mcap_reader(ByteReader bytes, const ReaderOptions& options) {
  return std::make_unique<McapReader>(std::move(bytes), options);
}

}  // namespace evmocap::io::detail
