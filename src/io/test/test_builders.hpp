#pragma once

// Test-side builders of containers the io tests need but have no real sample of.

#include <aedat4_events_generated.h>
#include <aedat4_ioheader_generated.h>
#include <zstd.h>

#include "test_support.hpp"

namespace evmocap::io::test {

inline const EventBuffer kArrayEvents{
    {1000001, 10, 20, kOn}, {1000002, 11, 21, kOff}, {1500000, 345, 259, kOn}};

inline void cdr_string(Bytes& b, const std::string& s) {
  b.align(4).u32(static_cast<std::uint32_t>(s.size() + 1)).text(s).u8(0);
}

inline std::vector<std::uint8_t> cdr_event_array(const EventBuffer& events) {
  Bytes b;
  b.u8(0).u8(1).u8(0).u8(0);
  b.i32(1).u32(0);
  cdr_string(b, "cam0");
  b.align(4).u32(260).u32(346).u32(static_cast<std::uint32_t>(events.size()));
  for (const Event& e : events) {
    b.align(2).u16(e.x).u16(e.y);
    b.align(4)
        .i32(static_cast<std::int32_t>(e.t_us / 1000000))
        .u32(static_cast<std::uint32_t>(e.t_us % 1000000 * 1000));
    b.u8(e.polarity);
  }
  return b.data;
}

/// An MCAP file with one CDR dvs_msgs/EventArray channel holding kArrayEvents in two messages.
inline void mcap_record(Bytes& out, std::uint8_t opcode, const Bytes& content) {
  out.u8(opcode).u64(content.data.size()).bytes(content.data);
}
inline void mcap_string(Bytes& b, const std::string& s) {
  b.u32(static_cast<std::uint32_t>(s.size())).text(s);
}

inline std::vector<std::uint8_t> mcap_file(bool zstd) {
  Bytes f;
  f.text("\x89MCAP0\r\n");
  Bytes header;
  mcap_string(header, "ros2");
  mcap_string(header, "evmocap-test");
  mcap_record(f, 0x01, header);
  Bytes inner;
  Bytes schema;
  schema.u16(1);
  mcap_string(schema, "dvs_msgs/msg/EventArray");
  mcap_string(schema, "ros2msg");
  schema.u32(0);
  mcap_record(inner, 0x03, schema);
  Bytes channel;
  channel.u16(3).u16(1);
  mcap_string(channel, "/dvs/events");
  mcap_string(channel, "cdr");
  channel.u32(0);
  mcap_record(inner, 0x04, channel);
  for (const EventBuffer& part : {EventBuffer(kArrayEvents.begin(), kArrayEvents.begin() + 1),
                                  EventBuffer(kArrayEvents.begin() + 1, kArrayEvents.end())}) {
    Bytes m;
    m.u16(3).u32(0).u64(0).u64(0).bytes(cdr_event_array(part));
    mcap_record(inner, 0x05, m);
  }
  std::vector<std::uint8_t> records = inner.data;
  if (zstd) {
    std::vector<std::uint8_t> out(ZSTD_compressBound(records.size()));
    out.resize(ZSTD_compress(out.data(), out.size(), records.data(), records.size(), 3));
    records = out;
  }
  Bytes chunk;
  chunk.u64(0).u64(0).u64(inner.data.size()).u32(0);
  mcap_string(chunk, zstd ? "zstd" : "");
  chunk.u64(records.size()).bytes(records);
  mcap_record(f, 0x06, chunk);
  Bytes data_end;
  data_end.u32(0);
  mcap_record(f, 0x0F, data_end);
  Bytes footer;
  footer.u64(0).u64(0).u32(0);
  mcap_record(f, 0x02, footer);
  f.text("\x89MCAP0\r\n");
  return f.data;
}

namespace fb = evmocap::io::aedat4;

/// An AEDAT 4 file of one 640x480 event stream in one packet.
inline std::vector<std::uint8_t> aedat4_file(fb::CompressionType compression,
                                             const std::vector<fb::Event>& events) {
  const std::string xml =
      "<dv version=\"2.0\"><node name=\"outInfo\" path=\"/\"><node name=\"0\" path=\"/0/\">"
      "<attr key=\"typeIdentifier\" type=\"string\">EVTS</attr><node name=\"info\" "
      "path=\"/0/info/\">"
      "<attr key=\"sizeX\" type=\"int\">640</attr><attr key=\"sizeY\" type=\"int\">480</attr>"
      "</node></node></node></dv>";
  flatbuffers::FlatBufferBuilder header;
  fb::FinishSizePrefixedIOHeaderBuffer(
      header, fb::CreateIOHeader(header, compression, -1, header.CreateString(xml)));
  flatbuffers::FlatBufferBuilder packet;
  fb::FinishSizePrefixedEventPacketBuffer(
      packet, fb::CreateEventPacket(packet, packet.CreateVectorOfStructs(events)));
  std::vector<std::uint8_t> content(packet.GetBufferPointer(),
                                    packet.GetBufferPointer() + packet.GetSize());
  if (compression == fb::CompressionType::Zstd) {
    std::vector<std::uint8_t> compressed(ZSTD_compressBound(content.size()));
    compressed.resize(
        ZSTD_compress(compressed.data(), compressed.size(), content.data(), content.size(), 3));
    content = compressed;
  }
  Bytes b;
  b.text("#!AER-DAT4.0\r\n").raw(header.GetBufferPointer(), header.GetSize());
  b.i32(0).i32(static_cast<std::int32_t>(content.size())).bytes(content);
  return b.data;
}

}  // namespace evmocap::io::test
