// Prophesee RAW files: '%' header lines, then EVT 2.0, 2.1 or 3.0 words.

#include <algorithm>
#include <cctype>
#include <charconv>
#include <evmocap/core/error.hpp>
#include <string>

#include "detail/evt_decoders.hpp"
#include "detail/readers.hpp"
#include "detail/text_util.hpp"

namespace evmocap::io::detail {
namespace {

constexpr std::size_t kMaxHeaderLine = 1 << 16;
constexpr SensorGeometry kEvtAddressLimits{2048, 2048};  // 11-bit addresses

struct RawHeader {
  std::vector<std::pair<std::string, std::string>> entries;
  std::optional<SensorGeometry> geometry;
  std::string camera;
  std::string date;
  std::string endianness;
  std::int64_t time_base_us{0};
};

std::optional<SensorGeometry> geometry_of_plugin(const std::string& plugin) {
  const std::string p = to_lower(plugin);
  if (p.find("gen3") != std::string::npos) return SensorGeometry{640, 480};
  if (p.find("gen4") != std::string::npos || p.find("imx636") != std::string::npos ||
      p.find("evk4") != std::string::npos || p.find("imx646") != std::string::npos) {
    return SensorGeometry{1280, 720};
  }
  if (p.find("genx320") != std::string::npos || p.find("imx8") != std::string::npos) {
    return SensorGeometry{320, 320};
  }
  return std::nullopt;
}

std::optional<SensorGeometry> geometry_of_generation(const std::string& generation) {
  if (generation.starts_with("3")) return SensorGeometry{640, 480};
  if (generation.starts_with("4")) return SensorGeometry{1280, 720};
  return std::nullopt;
}

RawHeader parse_raw_header(ByteReader& bytes) {
  RawHeader header;
  std::optional<SensorGeometry> from_format, from_geometry, from_plugin, from_generation;
  while (!bytes.at_end()) {
    const std::span<const std::uint8_t> first = bytes.peek(1);
    if (first.empty() || first[0] != '%') break;
    const std::uint64_t line_offset = bytes.offset();
    const std::string line = bytes.read_line(kMaxHeaderLine, "RAW header line");
    std::string_view rest = trim(std::string_view(line).substr(1));
    const std::size_t space = rest.find_first_of(" \t");
    const std::string key(rest.substr(0, space));
    const std::string value(space == std::string_view::npos ? "" : trim(rest.substr(space)));
    if (key == "end") break;
    if (key.empty()) continue;
    header.entries.emplace_back(key, value);
    if (key == "format") {
      // e.g. "EVT3;height=720;width=1280" or "EVT21;endianness=legacy;height=720;width=1280"
      std::optional<std::uint32_t> w, h;
      for (const std::string_view field : split(value, ';')) {
        const std::size_t eq = field.find('=');
        if (eq == std::string_view::npos) continue;
        const std::string_view k = trim(field.substr(0, eq)), v = trim(field.substr(eq + 1));
        if (k == "width") w = parse_uint(v);
        if (k == "height") h = parse_uint(v);
        if (k == "endianness") header.endianness = std::string(v);
      }
      if (w && h) from_format = checked_geometry(*w, *h, bytes, line_offset);
    } else if (key == "geometry") {
      const std::size_t x = value.find('x');
      const auto w = parse_uint(std::string_view(value).substr(0, x));
      const auto h =
          x == std::string::npos ? std::nullopt : parse_uint(std::string_view(value).substr(x + 1));
      if (!w || !h) bytes.fail("invalid geometry '" + value + "' in RAW header", line_offset);
      from_geometry = checked_geometry(*w, *h, bytes, line_offset);
    } else if (key == "plugin_name") {
      from_plugin = geometry_of_plugin(value);
      if (header.camera.empty()) header.camera = value;
    } else if (key == "sensor_generation") {
      from_generation = geometry_of_generation(value);
    } else if (key == "camera_integrator_name" || key == "integrator_name") {
      header.camera = value + (header.camera.empty() ? "" : " (" + header.camera + ")");
    } else if (key == "date") {
      header.date = value;
    } else if (key == "time_base_us") {  // evmocap's own extension, see docs/formats.md
      const auto base = parse_int(value);
      if (!base) bytes.fail("invalid time_base_us '" + value + "'", line_offset);
      header.time_base_us = *base;
    }
  }
  header.geometry = from_format     ? from_format
                    : from_geometry ? from_geometry
                    : from_plugin   ? from_plugin
                                    : from_generation;
  return header;
}

/// EVT 2.1 byte order: the header's endianness key, else the order under which the first words
/// look right: TIME_HIGH words (type 8) with an empty low half count most, then valid type
/// nibbles. Read in the wrong order, a TIME_HIGH word shows type 0 and its fields in the mask.
bool evt21_legacy_order(const RawHeader& header, ByteReader& bytes) {
  if (header.endianness == "legacy") return true;
  if (!header.endianness.empty()) return false;
  const std::span<const std::uint8_t> sample = bytes.peek(8 * 4096);
  const auto score = [&](bool legacy) {
    std::size_t time_words = 0, valid_types = 0;
    for (std::size_t i = 0; i + 8 <= sample.size(); i += 8) {
      const std::uint64_t w = Evt21Decoder::logical_word(sample.data() + i, legacy);
      const auto type = static_cast<unsigned>(w >> 60);
      time_words += type == 8 && static_cast<std::uint32_t>(w) == 0;
      valid_types +=
          type == 0 || type == 1 || type == 8 || type == 0xA || type == 0xE || type == 0xF;
    }
    return std::pair{time_words, valid_types};
  };
  return score(true) > score(false);
}

template <typename Decoder>
class RawReader final : public ReaderBase {
 public:
  RawReader(ByteReader bytes, const ReaderOptions& options, FileFormat format, RawHeader header,
            Decoder decoder)
      : ReaderBase(std::move(bytes), options, format), decoder_(std::move(decoder)) {
    info_.header = std::move(header.entries);
    info_.camera = std::move(header.camera);
    info_.recording_date = std::move(header.date);
    set_geometry(header.geometry);
  }

  std::optional<EventBatchView> next() override {
    DecodeOutput output = begin_batch();
    DecodeContext ctx{output, counters_, guard_, bytes_.name(), 0};
    while (output.room() >= kRoomNeeded) {
      const std::span<const std::uint8_t> window = next_records(Decoder::kWordBytes);
      if (window.empty()) break;
      ctx.base_offset = bytes_.offset();
      const std::size_t used = decoder_.decode(window.data(), window.size(), ctx);
      bytes_.consume(used);
      if (used == 0) break;
    }
    return end_batch(output, bytes_.at_end());
  }

 private:
  static constexpr std::size_t kRoomNeeded = 32;  // the most events one word can carry
  Decoder decoder_;
};

}  // namespace

std::unique_ptr<EventReader> open_raw_reader(ByteReader bytes, const ReaderOptions& options,
                                             FileFormat format) {
  RawHeader header = parse_raw_header(bytes);
  const SensorGeometry limits =
      options.geometry.value_or(header.geometry.value_or(kEvtAddressLimits));
  const std::int64_t base = header.time_base_us;
  switch (format) {
    case FileFormat::kEvt2:
      return std::make_unique<RawReader<Evt2Decoder>>(std::move(bytes), options, format,
                                                      std::move(header), Evt2Decoder(limits, base));
    case FileFormat::kEvt21: {
      const bool legacy = evt21_legacy_order(header, bytes);
      return std::make_unique<RawReader<Evt21Decoder>>(
          std::move(bytes), options, format, std::move(header), Evt21Decoder(limits, base, legacy));
    }
    case FileFormat::kEvt3:
      return std::make_unique<RawReader<Evt3Decoder>>(std::move(bytes), options, format,
                                                      std::move(header),
                                                      Evt3Decoder(limits, base, options.simd));
    default:
      throw ConfigError("format", "not a Prophesee RAW encoding");
  }
}

}  // namespace evmocap::io::detail
