// AEDAT 2.0 (jAER): '#' header lines, then 8-byte big-endian records {i32 address, i32 t_us}.

#include <evmocap/core/error.hpp>
#include <evmocap/io/bytes.hpp>
#include <string>

#include "detail/aedat2_layout.hpp"
#include "detail/reader_base.hpp"
#include "detail/readers.hpp"
#include "detail/text_util.hpp"

namespace evmocap::io::detail {
namespace {

constexpr std::size_t kRecordBytes = 8;
constexpr std::size_t kMaxHeaderLine = 1 << 20;

class Aedat2Reader final : public ReaderBase {
 public:
  Aedat2Reader(ByteReader bytes, const ReaderOptions& options)
      : ReaderBase(std::move(bytes), options, FileFormat::kAedat2), layout_(kDvs128Layout) {
    parse_header();
  }

  std::optional<EventBatchView> next() override {
    DecodeOutput output = begin_batch();
    while (output.room() > 0) {
      const std::span<const std::uint8_t> window = next_records(kRecordBytes, output.room());
      if (window.empty()) break;
      const std::size_t records = window.size() / kRecordBytes;
      const std::uint64_t base = bytes_.offset();
      for (std::size_t i = 0; i < records; ++i) {
        decode_record(window.data() + i * kRecordBytes, base + i * kRecordBytes, output);
      }
      bytes_.consume(records * kRecordBytes);
    }
    return end_batch(output, bytes_.at_end());
  }

 private:
  void decode_record(const std::uint8_t* r, std::uint64_t offset, DecodeOutput& output) {
    const std::uint32_t address = load_be32(r);
    const std::int64_t t = record_time(load_be32(r + 4), offset);
    if (address & layout_.other_mask) {
      ++counters_.other_packets;  // APS samples, IMU, or unknown special records
      return;
    }
    if (address & layout_.trigger_mask) {
      // DAVIS external input: bits 2..0 carry 2 falling, 3 rising, 4 pulse.
      const std::uint32_t edge = address & 7u;
      output.triggers->push_back(Trigger{t, 0, static_cast<std::uint8_t>(edge == 2 ? 0 : 1)});
      return;
    }
    const std::uint32_t raw_x = (address >> layout_.x_shift) & layout_.x_mask;
    const std::uint32_t raw_y = (address >> layout_.y_shift) & layout_.y_mask;
    if (raw_x >= limits_.width || raw_y >= limits_.height) {
      ++counters_.events_outside_sensor;
      note_problem(offset);
      return;
    }
    const bool bit = (address >> layout_.polarity_bit) & 1u;
    *output.out++ = Event{t, static_cast<std::uint16_t>(limits_.width - 1u - raw_x),
                          static_cast<std::uint16_t>(limits_.height - 1u - raw_y),
                          static_cast<std::uint8_t>(bit == layout_.on_when_set ? kOn : kOff)};
  }

  std::int64_t record_time(std::uint32_t raw, std::uint64_t offset) {
    // jAER's counter is a signed 32-bit µs count; read unsigned it is monotonic up to 2^32.
    std::int64_t t = time_.unwrap(raw);
    if (guard_.is_large_backward_step(t)) {
      // A timestamp reset (jAER inserts them, e.g. on sync): continue from where time was.
      ++counters_.timestamp_resets;
      note_problem(offset);
      time_.shift(guard_.last_t_us() - t);
      t = guard_.last_t_us();
    }
    return guard_.admit(t, counters_, bytes_.name(), offset);
  }

  void parse_header() {
    std::string chip;
    while (!bytes_.at_end()) {
      const auto first = bytes_.peek(1);
      if (first.empty() || first[0] != '#') break;
      // A binary record may start with '#'; a header line is text up to its newline.
      const std::span<const std::uint8_t> window = bytes_.peek(kMaxHeaderLine);
      const auto newline = std::find(window.begin(), window.end(), std::uint8_t{'\n'});
      if (newline == window.end() ||
          !is_text(std::span<const std::uint8_t>(window.begin(), newline))) {
        break;
      }
      const std::string line = bytes_.read_line(kMaxHeaderLine, "AEDAT 2 header line");
      const std::string_view text = trim(std::string_view(line).substr(1));
      if (text.starts_with("AEChip:")) {
        chip = std::string(trim(text.substr(7)));
        info_.header.emplace_back("AEChip", chip);
      } else if (text.starts_with("HardwareInterface:")) {
        info_.header.emplace_back("HardwareInterface", std::string(trim(text.substr(18))));
      } else if (text.starts_with("Creation time:") || text.starts_with("Start-Time:")) {
        info_.recording_date = std::string(trim(text.substr(text.find(':') + 1)));
      } else if (text.starts_with("!AER-DAT")) {
        info_.header.emplace_back("version", std::string(text.substr(1)));
      } else if (text.starts_with("evmocap time_base_us:")) {  // see docs/formats.md
        const auto base = parse_int(text.substr(21));
        if (!base) bytes_.fail("invalid time_base_us header line");
        time_ = Wrapped32Time(*base);
      }
    }
    const std::string chip_lower = to_lower(chip);
    const std::optional<SensorGeometry> chip_geometry = inivation_geometry(chip);
    bool davis = chip_lower.find("davis") != std::string::npos;
    if (chip.empty()) davis = addresses_look_like_davis();
    if (davis) {
      layout_ = davis_layout(chip_geometry.value_or(SensorGeometry{346, 260}));
      if (!chip_geometry) info_.header.emplace_back("geometry", "346x260 assumed (DAVIS346)");
    } else {
      layout_ = kDvs128Layout;
    }
    info_.camera = chip.empty() ? layout_.chip : chip;
    set_geometry(layout_.geometry);
    limits_ = *info_.geometry;
    layout_.geometry = limits_;
  }

  /// Without an AEChip line: DAVIS addresses use bits above 15, DVS128 addresses never do.
  bool addresses_look_like_davis() {
    const std::span<const std::uint8_t> sample = bytes_.peek(kRecordBytes * 4096);
    for (std::size_t i = 0; i + kRecordBytes <= sample.size(); i += kRecordBytes) {
      if (load_be32(sample.data() + i) & 0x7FFF0000u) return true;
    }
    return false;
  }

  Aedat2Layout layout_;
  SensorGeometry limits_{};
  Wrapped32Time time_;
};

}  // namespace

std::unique_ptr<EventReader> open_aedat2_reader(ByteReader bytes, const ReaderOptions& options) {
  return std::make_unique<Aedat2Reader>(std::move(bytes), options);
}

}  // namespace evmocap::io::detail
