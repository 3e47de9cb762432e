// ROS 1 bags (format 2.0): "#ROSBAG V2.0\n", then records {u32 header length, header fields
// "name=value", u32 data length, data}. Messages live in chunks (none, lz4 or bz2 compressed).

#include <cstring>
#include <evmocap/core/error.hpp>
#include <evmocap/io/bytes.hpp>
#include <map>
#include <string>

#include "detail/compression.hpp"
#include "detail/readers.hpp"
#include "detail/ros_reader_base.hpp"

namespace evmocap::io::detail {
namespace {

constexpr std::string_view kMagic = "#ROSBAG V2.0\n";
constexpr std::uint32_t kMaxHeaderBytes = 1u << 20;
constexpr std::uint32_t kMaxDataBytes = 1u << 30;

constexpr std::uint8_t kOpMessageData = 0x02;
constexpr std::uint8_t kOpChunk = 0x05;
constexpr std::uint8_t kOpConnection = 0x07;

/// "name=value" fields of a record header (or of a connection's data).
class Fields {
 public:
  Fields(std::span<const std::uint8_t> bytes, const ByteReader& file, std::uint64_t offset) {
    std::size_t p = 0;
    while (p < bytes.size()) {
      if (bytes.size() - p < 4) file.fail("truncated bag record header", offset);
      const std::uint32_t length = load_le32(bytes.data() + p);
      p += 4;
      if (length > bytes.size() - p) file.fail("bag header field exceeds its header", offset);
      const std::string_view field(reinterpret_cast<const char*>(bytes.data() + p), length);
      p += length;
      const std::size_t eq = field.find('=');
      if (eq == std::string_view::npos) file.fail("bag header field without '='", offset);
      fields_.emplace(std::string(field.substr(0, eq)), field.substr(eq + 1));
    }
  }
  [[nodiscard]] std::optional<std::string_view> get(const std::string& name) const {
    const auto it = fields_.find(name);
    if (it == fields_.end()) return std::nullopt;
    return it->second;
  }
  template <typename T>
  [[nodiscard]] std::optional<T> number(const std::string& name) const {
    const auto v = get(name);
    if (!v || v->size() != sizeof(T)) return std::nullopt;
    T value{};
    std::memcpy(&value, v->data(), sizeof(T));
    return value;
  }

 private:
  std::map<std::string, std::string_view, std::less<>> fields_;
};

class Rosbag1Reader final : public RosReaderBase {
 public:
  Rosbag1Reader(ByteReader bytes, const ReaderOptions& options)
      : RosReaderBase(std::move(bytes), options, FileFormat::kRosbag1) {
    char magic[kMagic.size()];
    bytes_.read_exact(magic, sizeof magic, "bag version line");
    if (std::string_view(magic, sizeof magic) != kMagic) {
      bytes_.fail("not a ROS 1 bag (bad version line)", 0);
    }
    set_geometry(std::nullopt);
  }

 private:
  bool next_message(RosMessage& message) override {
    while (true) {
      if (chunk_position_ < chunk_.size()) {
        if (next_in_chunk(message)) return true;
        continue;
      }
      if (bytes_.at_end()) return false;
      const std::uint64_t at = bytes_.offset();
      record_header_.resize(read_length(kMaxHeaderBytes, "bag record header"));
      bytes_.read_exact(record_header_.data(), record_header_.size(), "bag record header");
      const Fields header(record_header_, bytes_, at);
      const std::uint32_t data_length = read_length(kMaxDataBytes, "bag record data");
      const auto op = header.number<std::uint8_t>("op");
      if (!op) bytes_.fail("bag record without an op field", at);
      if (*op == kOpChunk) {
        load_chunk(header, data_length, at);
      } else if (*op == kOpConnection || *op == kOpMessageData) {
        message_data_.resize(data_length);
        bytes_.read_exact(message_data_.data(), message_data_.size(), "bag record data");
        if (handle_record(*op, header, message_data_, at, message)) return true;
      } else {
        bytes_.skip(data_length, "bag record data");
      }
    }
  }

  std::uint32_t read_length(std::uint32_t limit, std::string_view what) {
    const std::uint64_t at = bytes_.offset();
    const auto length = bytes_.read_le<std::uint32_t>(what);
    if (length > limit) {
      bytes_.fail("invalid " + std::string(what) + " length " + std::to_string(length), at);
    }
    if (length > bytes_.remaining()) {
      bytes_.fail("truncated " + std::string(what) + ": needs " + std::to_string(length) +
                      " bytes, " + std::to_string(bytes_.remaining()) + " left",
                  at);
    }
    return length;
  }

  void load_chunk(const Fields& header, std::uint32_t data_length, std::uint64_t at) {
    const std::string compression(header.get("compression").value_or("none"));
    const auto size = header.number<std::uint32_t>("size");
    if (!size || *size > kMaxDataBytes) bytes_.fail("bag chunk without a valid size", at);
    chunk_offset_ = at;
    chunk_position_ = 0;
    record_data_.resize(data_length);
    bytes_.read_exact(record_data_.data(), record_data_.size(), "bag chunk");
    if (compression == "none") {
      chunk_ = record_data_;
      return;
    }
    const std::optional<Decompressor::Codec> codec = codec_from_name(compression);
    if (!codec) bytes_.fail("unsupported bag chunk compression '" + compression + "'", at);
    try {
      chunk_ = decompressors_.decompress(*codec, record_data_, *size, *size);
    } catch (const DecompressionFailure& failure) {
      bytes_.fail("bag chunk: " + failure.what, at);
    }
    if (chunk_.size() != *size) bytes_.fail("bag chunk decompresses to the wrong size", at);
  }

  /// The next record inside the current chunk.
  bool next_in_chunk(RosMessage& message) {
    const auto chunk_fail = [&](const std::string& what) -> void {
      bytes_.fail("in bag chunk: " + what, chunk_offset_);
    };
    const std::span<const std::uint8_t> rest = chunk_.subspan(chunk_position_);
    if (rest.size() < 4) chunk_fail("truncated record");
    const std::uint32_t header_length = load_le32(rest.data());
    if (header_length > rest.size() - 4 || rest.size() - 4 - header_length < 4)
      chunk_fail("truncated record header");
    const Fields header(rest.subspan(4, header_length), bytes_, chunk_offset_);
    const std::uint32_t data_length = load_le32(rest.data() + 4 + header_length);
    if (data_length > rest.size() - 8 - header_length) chunk_fail("truncated record data");
    chunk_position_ += 8 + std::size_t{header_length} + data_length;
    const auto op = header.number<std::uint8_t>("op");
    if (!op) chunk_fail("record without an op field");
    return handle_record(*op, header, rest.subspan(8 + header_length, data_length), chunk_offset_,
                         message);
  }

  bool handle_record(std::uint8_t op, const Fields& header, std::span<const std::uint8_t> data,
                     std::uint64_t at, RosMessage& message) {
    const auto conn = header.number<std::uint32_t>("conn");
    if (!conn) bytes_.fail("bag record without a conn field", at);
    if (op == kOpConnection) {
      const Fields connection(data, bytes_, at);
      const std::string topic(header.get("topic").value_or(connection.get("topic").value_or("")));
      const std::string type(connection.get("type").value_or(""));
      if (!selected_conn_ && offer_topic(topic, type, RosSerialization::kRos1))
        selected_conn_ = *conn;
      return false;
    }
    if (op != kOpMessageData || !selected_conn_ || *conn != *selected_conn_) return false;
    message.data = data;
    message.file_offset = at;
    return true;
  }

  std::vector<std::uint8_t> record_header_;
  std::vector<std::uint8_t> record_data_;   // a chunk as stored
  std::vector<std::uint8_t> message_data_;  // a record outside chunks
  std::span<const std::uint8_t> chunk_;     // record_data_ or a decompressor's buffer
  DecompressorSet decompressors_;
  std::size_t chunk_position_{0};
  std::uint64_t chunk_offset_{0};
  std::optional<std::uint32_t> selected_conn_;
};

}  // namespace

std::unique_ptr<EventReader> open_rosbag1_reader(ByteReader bytes, const ReaderOptions& options) {
  return std::make_unique<Rosbag1Reader>(std::move(bytes), options);
}

}  // namespace evmocap::io::detail
