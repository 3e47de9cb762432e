// Prophesee .dat: '%' header lines, then (version >= 1) one byte event type and one byte event
// size, then 8-byte little-endian records {u32 t_us, u32 data}: x = bits 13..0,
// y = bits 27..14, polarity = bits 31..28.

#include <evmocap/core/error.hpp>
#include <evmocap/io/bytes.hpp>
#include <string>

#include "detail/reader_base.hpp"
#include "detail/readers.hpp"
#include "detail/text_util.hpp"

namespace evmocap::io::detail {
namespace {

constexpr std::size_t kRecordBytes = 8;
constexpr std::size_t kMaxHeaderLine = 1 << 16;
constexpr std::uint8_t kTypeEvent2d = 0x00;
constexpr std::uint8_t kTypeEventCd = 0x0C;

class DatReader final : public ReaderBase {
 public:
  DatReader(ByteReader bytes, const ReaderOptions& options)
      : ReaderBase(std::move(bytes), options, FileFormat::kDat) {
    parse_header();
    limits_ = limits_or(SensorGeometry{16384, 16384});  // 14-bit fields
  }

  std::optional<EventBatchView> next() override {
    DecodeOutput output = begin_batch();
    while (output.room() > 0) {
      const std::span<const std::uint8_t> window = next_records(kRecordBytes, output.room());
      if (window.empty()) break;
      const std::size_t records = window.size() / kRecordBytes;
      const std::uint64_t base = bytes_.offset();
      for (std::size_t i = 0; i < records; ++i) {
        const std::uint8_t* r = window.data() + i * kRecordBytes;
        const std::int64_t t_us = time_.unwrap(load_le32(r));
        const std::uint32_t data = load_le32(r + 4);
        const std::uint32_t x = data & 0x3FFFu;
        const std::uint32_t y = (data >> 14) & 0x3FFFu;
        const std::uint32_t polarity = data >> 28;
        const std::uint64_t offset = base + i * kRecordBytes;
        if (polarity > 1) {
          ++counters_.invalid_words;
          note_problem(offset);
          continue;
        }
        if (!limits_.contains(x, y)) {
          ++counters_.events_outside_sensor;
          note_problem(offset);
          continue;
        }
        const std::int64_t t = guard_.admit(t_us, counters_, bytes_.name(), offset);
        *output.out++ = Event{t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                              static_cast<std::uint8_t>(polarity)};
      }
      bytes_.consume(records * kRecordBytes);
    }
    return end_batch(output, bytes_.at_end());
  }

 private:
  void parse_header() {
    std::optional<std::uint32_t> width, height;
    int version = 0;
    while (!bytes_.at_end()) {
      const auto first = bytes_.peek(1);
      if (first.empty() || first[0] != '%') break;
      const std::uint64_t line_offset = bytes_.offset();
      const std::string line = bytes_.read_line(kMaxHeaderLine, "DAT header line");
      const std::string_view rest = trim(std::string_view(line).substr(1));
      const std::size_t space = rest.find_first_of(" \t");
      const std::string key(rest.substr(0, space));
      const std::string value(space == std::string_view::npos ? "" : trim(rest.substr(space)));
      if (key.empty() || key == "end") continue;
      info_.header.emplace_back(key, value);
      const std::string k = to_lower(key);
      if (k == "version") {
        const auto v = parse_uint(value);
        if (!v) bytes_.fail("invalid DAT version '" + value + "'", line_offset);
        version = static_cast<int>(*v);
      } else if (k == "width") {
        width = parse_uint(value);
      } else if (k == "height") {
        height = parse_uint(value);
      } else if (k == "geometry") {
        const std::size_t x = value.find('x');
        if (x != std::string::npos) {
          width = parse_uint(std::string_view(value).substr(0, x));
          height = parse_uint(std::string_view(value).substr(x + 1));
        }
      } else if (k == "date") {
        info_.recording_date = value;
      } else if (k == "time_base_us") {  // evmocap's extension, see docs/formats.md
        const auto base = parse_int(value);
        if (!base) bytes_.fail("invalid time_base_us '" + value + "'", line_offset);
        time_ = Wrapped32Time(*base);
      }
      if (width && height) {
        set_geometry(checked_geometry(*width, *height, bytes_, line_offset));
      }
    }
    if (!info_.geometry) set_geometry(std::nullopt);
    if (version >= 1) {
      std::uint8_t type_and_size[2];
      bytes_.read_exact(type_and_size, 2, "DAT event type and size");
      if (type_and_size[0] != kTypeEvent2d && type_and_size[0] != kTypeEventCd) {
        bytes_.fail("unsupported DAT event type " + std::to_string(type_and_size[0]) +
                        " (only CD events are read)",
                    bytes_.offset() - 2);
      }
      if (type_and_size[1] != kRecordBytes) {
        bytes_.fail("unsupported DAT event size " + std::to_string(type_and_size[1]) + " (want 8)",
                    bytes_.offset() - 1);
      }
    }
  }

  SensorGeometry limits_{};
  Wrapped32Time time_;
};

}  // namespace

std::unique_ptr<EventReader> open_dat_reader(ByteReader bytes, const ReaderOptions& options) {
  return std::make_unique<DatReader>(std::move(bytes), options);
}

}  // namespace evmocap::io::detail
