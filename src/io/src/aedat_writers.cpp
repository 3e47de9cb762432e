// AEDAT 2.0 (DVS128 and DAVIS layouts) and AEDAT 4.0 (LZ4) writers.

#include <aedat4_events_generated.h>
#include <aedat4_ioheader_generated.h>
#include <aedat4_triggers_generated.h>

#include <evmocap/core/error.hpp>
#include <evmocap/core/version.hpp>
#include <evmocap/io/bytes.hpp>
#include <string>

#include "detail/aedat2_layout.hpp"
#include "detail/compression.hpp"
#include "detail/writer_base.hpp"

namespace evmocap::io::detail {
namespace {

namespace fb = evmocap::io::aedat4;

/// The jAER chip class that names a sensor size, as AEDAT 2 headers do.
const char* jaer_chip_class(SensorGeometry g) {
  if (g == SensorGeometry{128, 128}) return "ch.unizh.ini.jaer.chip.retina.DVS128";
  if (g == SensorGeometry{240, 180}) return "eu.seebetter.ini.chips.davis.DAVIS240C";
  if (g == SensorGeometry{346, 260}) return "eu.seebetter.ini.chips.davis.Davis346B";
  if (g == SensorGeometry{640, 480}) return "eu.seebetter.ini.chips.davis.Davis640";
  return nullptr;
}

class Aedat2Writer final : public WriterBase {
 public:
  Aedat2Writer(const std::filesystem::path& path, const WriterOptions& options)
      : WriterBase(path, options, "AEDAT 2.0", SensorGeometry{640, 480}, true),
        layout_(options.geometry == SensorGeometry{128, 128} ? kDvs128Layout
                                                             : davis_layout(*options.geometry)) {
    if (jaer_chip_class(geometry_) == nullptr) {
      throw ConfigError("geometry",
                        "AEDAT 2.0 describes jAER chips: 128x128 (DVS128), 240x180, 346x260 or "
                        "640x480 (DAVIS), not " +
                            std::to_string(geometry_.width) + "x" +
                            std::to_string(geometry_.height),
                        out_.name());
    }
    layout_.geometry = geometry_;
  }

  void write(EventSpan events) override {
    check(events);
    if (!events.empty()) ensure_header(events.front().t_us);
    for (const Event& e : events) {
      flush_triggers(e.t_us, [this](const Trigger& t) { emit_trigger(t); });
      record(layout_.encode(e), e.t_us);
    }
    events_written_ += events.size();
  }

 private:
  void write_header(std::int64_t first_t_us) override {
    base_us_ = counter_base(first_t_us, 32);
    last_written_ = first_t_us;
    std::string h = "#!AER-DAT2.0\r\n";
    h += std::string("# This is a raw AE data file created by evmocap ") + kVersionString + "\r\n";
    h += "# Data format is int32 address, int32 timestamp (8 bytes total), repeated for each "
         "event\r\n";
    h += "# Timestamps tick is 1 us\r\n";
    h += std::string("# AEChip: ") + jaer_chip_class(geometry_) + "\r\n";
    if (!options_.recording_date.empty())
      h += "# Creation time: " + options_.recording_date + "\r\n";
    if (base_us_ != 0) h += "# evmocap time_base_us: " + std::to_string(base_us_) + "\r\n";
    out_.write(h);
  }

  void emit_trigger(const Trigger& t) override {
    ensure_header(t.t_us);
    // DVS128: the sync bit; DAVIS: bit 10 with the edge in bits 2..0 (3 rising, 2 falling).
    const std::uint32_t address =
        layout_.geometry == SensorGeometry{128, 128} ? 0x8000u : 0x400u | (t.value != 0 ? 3u : 2u);
    record(address, std::max(t.t_us, last_written_));
  }

  void record(std::uint32_t address, std::int64_t t_us) {
    if (t_us - last_written_ >= (std::int64_t{1} << 31)) {
      throw ConfigError("events", "AEDAT 2.0 cannot hold a gap of 2^31 us (35.8 min) or more",
                        out_.name());
    }
    std::uint8_t* r = out_.reserve(8);
    store_be32(r, address);
    store_be32(r + 4, static_cast<std::uint32_t>((t_us - base_us_) & 0xFFFFFFFF));
    last_written_ = t_us;
  }

  Aedat2Layout layout_;
  std::int64_t base_us_{0};
  std::int64_t last_written_{0};
};

// ---------------------------------------------------------------------------------------------
constexpr std::int32_t kEventsStream = 0;
constexpr std::int32_t kTriggersStream = 1;

std::string info_node(SensorGeometry g, const std::string& camera, const char* compression) {
  const std::string size = "                <attr key=\"sizeX\" type=\"int\">" +
                           std::to_string(g.width) +
                           "</attr>\n                <attr key=\"sizeY\" type=\"int\">" +
                           std::to_string(g.height) + "</attr>\n";
  const auto stream = [&](int id, const char* type, const char* name, const char* description,
                          bool sized) {
    const std::string path = "/mainloop/Recorder/outInfo/" + std::to_string(id) + "/";
    return "        <node name=\"" + std::to_string(id) + "\" path=\"" + path + "\">\n" +
           "            <attr key=\"compression\" type=\"string\">" + compression + "</attr>\n" +
           "            <attr key=\"originalOutputName\" type=\"string\">" + name + "</attr>\n" +
           "            <attr key=\"typeDescription\" type=\"string\">" + description +
           "</attr>\n" + "            <attr key=\"typeIdentifier\" type=\"string\">" + type +
           "</attr>\n" + "            <node name=\"info\" path=\"" + path + "info/\">\n" +
           (sized ? size : "") + "                <attr key=\"source\" type=\"string\">" + camera +
           "</attr>\n" + "            </node>\n        </node>\n";
  };
  return "<dv version=\"2.0\">\n    <node name=\"outInfo\" "
         "path=\"/mainloop/Recorder/outInfo/\">\n" +
         stream(kEventsStream, "EVTS", "events", "Array of events (polarity ON/OFF).", true) +
         stream(kTriggersStream, "TRIG", "triggers", "External triggers and special signals.",
                false) +
         "    </node>\n</dv>\n";
}

class Aedat4Writer final : public WriterBase {
 public:
  Aedat4Writer(const std::filesystem::path& path, const WriterOptions& options)
      : WriterBase(path, options, "AEDAT 4.0", SensorGeometry{32767, 32767}, true) {
    if (options.aedat4_packet_events == 0) throw ConfigError("aedat4_packet_events", "must be > 0");
    const char* compression = options.aedat4_lz4_high ? "LZ4_HIGH" : "LZ4";
    flatbuffers::FlatBufferBuilder builder(4096);
    const auto node = builder.CreateString(info_node(geometry_, options.camera, compression));
    // No packet table (data_table_position -1): readers walk the packets, as for interrupted
    // recordings.
    const auto header = fb::CreateIOHeader(
        builder, options.aedat4_lz4_high ? fb::CompressionType::Lz4High : fb::CompressionType::Lz4,
        -1, node);
    fb::FinishSizePrefixedIOHeaderBuffer(builder, header);
    out_.write("#!AER-DAT4.0\r\n");
    out_.write(builder.GetBufferPointer(), builder.GetSize());
    packet_.reserve(options.aedat4_packet_events);
  }

  void write(EventSpan events) override {
    check(events);
    for (const Event& e : events) {
      if (!pending_triggers_.empty() && pending_triggers_.front().t_us <= e.t_us)
        write_triggers_packet(e.t_us);
      packet_.emplace_back(e.t_us, static_cast<std::int16_t>(e.x), static_cast<std::int16_t>(e.y),
                           e.polarity == kOn);
      if (packet_.size() == options_.aedat4_packet_events) write_events_packet();
    }
    events_written_ += events.size();
  }

  void close() override {
    write_events_packet();
    write_triggers_packet(std::numeric_limits<std::int64_t>::max());
    out_.commit();
  }
  void write_header(std::int64_t) override {}  // written by the constructor

 private:
  void write_events_packet() {
    if (packet_.empty()) return;
    flatbuffers::FlatBufferBuilder builder(packet_.size() * sizeof(fb::Event) + 64);
    const auto elements = builder.CreateVectorOfStructs(packet_);
    fb::FinishSizePrefixedEventPacketBuffer(builder, fb::CreateEventPacket(builder, elements));
    write_packet(kEventsStream, builder);
    packet_.clear();
  }

  void write_triggers_packet(std::int64_t up_to_us) {
    flatbuffers::FlatBufferBuilder builder(1024);
    std::vector<flatbuffers::Offset<fb::Trigger>> triggers;
    flush_triggers(up_to_us, [&](const Trigger& t) {
      fb::TriggerSource source = fb::TriggerSource::ExternalSignalRisingEdge;
      if (t.channel == 0 && t.value == 0) source = fb::TriggerSource::ExternalSignalFallingEdge;
      if (t.channel != 0) {
        source = t.value != 0 ? fb::TriggerSource::ExternalGeneratorRisingEdge
                              : fb::TriggerSource::ExternalGeneratorFallingEdge;
      }
      triggers.push_back(fb::CreateTrigger(builder, t.t_us, source));
    });
    if (triggers.empty()) return;
    write_events_packet();  // keep the events before these triggers first in the file
    fb::FinishSizePrefixedTriggerPacketBuffer(
        builder, fb::CreateTriggerPacket(builder, builder.CreateVector(triggers)));
    write_packet(kTriggersStream, builder);
  }

  void write_packet(std::int32_t stream, const flatbuffers::FlatBufferBuilder& builder) {
    compressed_.clear();
    try {
      compress_lz4_frame(
          std::span<const std::uint8_t>(builder.GetBufferPointer(), builder.GetSize()), compressed_,
          options_.aedat4_lz4_high);
    } catch (const DecompressionFailure& failure) {
      throw IoError(failure.what, out_.name(), out_.offset());
    }
    std::uint8_t header[8];
    store_le32(header, static_cast<std::uint32_t>(stream));
    store_le32(header + 4, static_cast<std::uint32_t>(compressed_.size()));
    out_.write(header, sizeof header);
    out_.write(compressed_);
  }

  std::vector<fb::Event> packet_;
  std::vector<std::uint8_t> compressed_;
};

}  // namespace

std::unique_ptr<EventWriter> open_aedat2_writer(const std::filesystem::path& path,
                                                const WriterOptions& options) {
  return std::make_unique<Aedat2Writer>(path, options);
}

std::unique_ptr<EventWriter> open_aedat4_writer(const std::filesystem::path& path,
                                                const WriterOptions& options) {
  return std::make_unique<Aedat4Writer>(path, options);
}

}  // namespace evmocap::io::detail
