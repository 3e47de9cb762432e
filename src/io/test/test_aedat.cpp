// AEDAT 2.0, 3.1 and 4.0 decoding on hand-built files.

#include <gtest/gtest.h>

#include <cstring>
#include <evmocap/core/error.hpp>
#include <evmocap/io/bytes.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/event_writer.hpp>

#include "test_builders.hpp"

namespace evmocap::io {
namespace {

using test::Bytes;

EventRecording read_bytes(const std::vector<std::uint8_t>& bytes, const std::string& name,
                          ReaderOptions options = {}) {
  test::TempDir dir;
  test::write_file(dir / name, bytes);
  return read_all_events(dir / name, options);
}

Bytes aedat2_header(const std::string& chip) {
  Bytes b;
  b.text("#!AER-DAT2.0\r\n# This is a raw AE data file\r\n");
  if (!chip.empty()) b.text("# AEChip: " + chip + "\r\n");
  b.text("# End of header\r\n");
  return b;
}

void be_record(Bytes& b, std::uint32_t address, std::uint32_t t) {
  for (int i = 3; i >= 0; --i) b.u8(static_cast<std::uint8_t>(address >> (8 * i)));
  for (int i = 3; i >= 0; --i) b.u8(static_cast<std::uint8_t>(t >> (8 * i)));
}

TEST(Aedat2, Dvs128FollowsJaerOrientationAndPolarity) {
  // jAER: x = 127 - raw x, rows from the bottom, raw polarity 0 = ON.
  Bytes b = aedat2_header("ch.unizh.ini.jaer.chip.retina.DVS128");
  be_record(b, 0x0000, 10);                      // raw (0, 0), bit 0 clear
  be_record(b, 127u << 8 | 127u << 1 | 1u, 20);  // raw (127, 127), bit 0 set
  be_record(b, 5u << 8 | 3u << 1, 30);           // raw (3, 5)
  be_record(b, 0x8000, 40);                      // external sync
  const auto r = read_bytes(b.data, "a.aedat");
  ASSERT_EQ(r.events.size(), 3u);
  EXPECT_EQ(r.events[0], (Event{10, 127, 127, kOn}));
  EXPECT_EQ(r.events[1], (Event{20, 0, 0, kOff}));
  EXPECT_EQ(r.events[2], (Event{30, 124, 122, kOn}));
  ASSERT_EQ(r.triggers.size(), 1u);
  EXPECT_EQ(r.triggers[0].t_us, 40);
  EXPECT_EQ(*r.info.geometry, (SensorGeometry{128, 128}));
}

TEST(Aedat2, DavisLayoutSkipsApsAndReadsTriggers) {
  Bytes b = aedat2_header("eu.seebetter.ini.chips.davis.Davis346B");
  be_record(b, 1u << 11, 5);                 // raw (0, 0) ON
  be_record(b, 259u << 22 | 345u << 12, 6);  // raw (345, 259) OFF
  be_record(b, 0x80000000u | 12345u, 7);     // APS sample
  be_record(b, 1u << 10 | 3u, 8);            // external input, rising
  be_record(b, 1u << 10 | 2u, 9);            // external input, falling
  be_record(b, 300u << 22 | 1u << 11, 10);   // raw y 300: off the 346x260 sensor
  const auto r = read_bytes(b.data, "a.aedat");
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[0], (Event{5, 345, 259, kOn}));
  EXPECT_EQ(r.events[1], (Event{6, 0, 0, kOff}));
  ASSERT_EQ(r.triggers.size(), 2u);
  EXPECT_EQ(r.triggers[0], (Trigger{8, 0, 1}));
  EXPECT_EQ(r.triggers[1], (Trigger{9, 0, 0}));
  EXPECT_EQ(r.counters.other_packets, 1u);
  EXPECT_EQ(r.counters.events_outside_sensor, 1u);
}

TEST(Aedat2, TimestampWrapAndResetKeepTimeMonotonic) {
  Bytes b = aedat2_header("DVS128");
  be_record(b, 0, 0x7FFFFFFFu);  // signed maximum
  be_record(b, 0, 0x80000005u);  // negative as int32: unsigned it continues
  be_record(b, 0, 0xFFFFFFF0u);
  be_record(b, 0, 0x00000010u);  // the 32-bit wrap
  be_record(b, 0, 0x00100020u);  // a second later
  be_record(b, 0, 0x00000001u);  // a timestamp reset (big step back, not a wrap)
  be_record(b, 0, 0x00000011u);
  const auto r = read_bytes(b.data, "a.aedat");
  ASSERT_EQ(r.events.size(), 7u);
  EXPECT_EQ(r.events[1].t_us, 0x80000005);
  EXPECT_EQ(r.events[3].t_us, (std::int64_t{1} << 32) + 0x10);
  EXPECT_EQ(r.events[5].t_us, r.events[4].t_us);  // continues where time was
  EXPECT_EQ(r.events[6].t_us, r.events[4].t_us + 0x10);
  EXPECT_EQ(r.counters.timestamp_resets, 1u);
}

TEST(Aedat2, WithoutChipLineGuessesTheLayoutFromAddresses) {
  Bytes dvs = aedat2_header("");
  be_record(dvs, 1u << 1, 1);
  EXPECT_EQ(read_bytes(dvs.data, "a.aedat").events[0].x, 126);
  Bytes davis = aedat2_header("");
  be_record(davis, 100u << 12 | 1u << 11, 1);
  const auto r = read_bytes(davis.data, "b.aedat");
  EXPECT_EQ(*r.info.geometry, (SensorGeometry{346, 260}));
  EXPECT_EQ(r.events[0].x, 245);
}

TEST(Aedat2, ARecordStartingWithHashIsData) {
  Bytes b = aedat2_header("Davis346B");
  be_record(b, 0x23000000u | 1u << 11, 1);  // first byte '#', y raw 140
  const auto r = read_bytes(b.data, "a.aedat");
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].y, 259 - 140);
}

// AEDAT 3.1 ------------------------------------------------------------------------------------
Bytes aedat3_header() {
  Bytes b;
  b.text(
      "#!AER-DAT3.1\r\n#Format: RAW\r\n#Source 1: DAVIS346B\r\n#Start-Time: 2020-01-02 03:04:05 "
      "(TZ+0000)\r\n#!END-HEADER\r\n");
  return b;
}

void packet_header(Bytes& b, std::int16_t type, std::int32_t size, std::int32_t overflow,
                   std::int32_t capacity, std::int32_t number) {
  b.u16(static_cast<std::uint16_t>(type))
      .u16(1)
      .i32(size)
      .i32(4)
      .i32(overflow)
      .i32(capacity)
      .i32(number)
      .i32(number);
}

std::uint32_t polarity_data(std::uint32_t x, std::uint32_t y, std::uint32_t p, bool valid = true) {
  return x << 17 | y << 2 | p << 1 | (valid ? 1u : 0u);
}

TEST(Aedat3, DecodesPolarityAndSpecialPackets) {
  Bytes b = aedat3_header();
  packet_header(b, 1, 8, 0, 4, 3);  // one padding slot
  b.u32(polarity_data(10, 20, 1)).i32(100);
  b.u32(polarity_data(11, 21, 0, false)).i32(101);  // invalid: skipped
  b.u32(polarity_data(345, 259, 0)).i32(102);
  b.u32(0xDEADBEEF).i32(0);         // capacity padding
  packet_header(b, 2, 4, 0, 2, 2);  // a frame packet: skipped whole
  b.u32(1).u32(2);
  packet_header(b, 0, 8, 0, 1, 1);  // special: external input rising edge
  b.u32(2u << 1 | 1u).i32(150);
  packet_header(b, 1, 8, 1, 1, 1);  // overflow 1: t = 2^31 + ts
  b.u32(polarity_data(1, 2, 1)).i32(7);
  const auto r = read_bytes(b.data, "a.aedat3");
  EXPECT_EQ(r.info.format, FileFormat::kAedat3);
  EXPECT_EQ(r.info.camera, "DAVIS346B");
  EXPECT_EQ(*r.info.geometry, (SensorGeometry{346, 260}));
  ASSERT_EQ(r.events.size(), 3u);
  EXPECT_EQ(r.events[0], (Event{100, 10, 20, kOn}));
  EXPECT_EQ(r.events[1], (Event{102, 345, 259, kOff}));
  EXPECT_EQ(r.events[2], (Event{(std::int64_t{1} << 31) + 7, 1, 2, kOn}));
  ASSERT_EQ(r.triggers.size(), 1u);
  EXPECT_EQ(r.triggers[0], (Trigger{150, 0, 1}));
  EXPECT_EQ(r.counters.packets, 2u);
  EXPECT_EQ(r.counters.other_packets, 1u);
}

TEST(Aedat3, TimestampResetIsRebased) {
  Bytes b = aedat3_header();
  packet_header(b, 1, 8, 0, 1, 1);
  b.u32(polarity_data(1, 1, 1)).i32(5000000);
  packet_header(b, 0, 8, 0, 1, 1);
  b.u32(1u << 1 | 1u).i32(5000001);  // TIMESTAMP_RESET
  packet_header(b, 1, 8, 0, 1, 1);
  b.u32(polarity_data(1, 1, 1)).i32(10);
  const auto r = read_bytes(b.data, "a.aedat3");
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[1].t_us, 5000000);
  EXPECT_EQ(r.counters.timestamp_resets, 1u);
}

TEST(Aedat3, TruncatedOrInvalidPacketsAreErrorsWithOffsets) {
  Bytes b = aedat3_header();
  const std::size_t header = b.data.size();
  packet_header(b, 1, 8, 0, 100, 100);
  b.u32(polarity_data(1, 1, 1)).i32(5);
  try {
    read_bytes(b.data, "a.aedat3");
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_EQ(e.byte_offset(), header);
    EXPECT_NE(std::string(e.what()).find("truncated AEDAT 3 packet"), std::string::npos);
  }
  Bytes bad = aedat3_header();
  packet_header(bad, 1, 8, 0, 1, 2);  // number > capacity
  bad.u32(0).i32(0);
  EXPECT_THROW(read_bytes(bad.data, "b.aedat3"), FormatError);
}

// AEDAT 4.0 ------------------------------------------------------------------------------------
using test::aedat4_file;
namespace fb = evmocap::io::aedat4;

TEST(Aedat4, ReadsZstdAndUncompressedPackets) {
  const std::vector<fb::Event> events{
      {100, 1, 2, true}, {101, 639, 479, false}, {102, 640, 0, true}};
  for (const auto compression : {fb::CompressionType::None, fb::CompressionType::Zstd}) {
    const auto r = read_bytes(aedat4_file(compression, events), "a.aedat4");
    ASSERT_EQ(r.events.size(), 2u);
    EXPECT_EQ(r.events[0], (Event{100, 1, 2, kOn}));
    EXPECT_EQ(r.events[1], (Event{101, 639, 479, kOff}));
    EXPECT_EQ(r.counters.events_outside_sensor, 1u);
  }
}

TEST(Aedat4, EveryDefectIsFoundAtEveryPositionOfAPacket) {
  // Packets are checked four elements at a time; a defect in any lane, and in the tail, must
  // send the packet down the event-by-event path.
  constexpr int kEvents = 41;
  const auto clean = [] {
    std::vector<fb::Event> events;
    for (int i = 0; i < kEvents; ++i)
      events.emplace_back(1000 + 10 * i, static_cast<std::int16_t>(i),
                          static_cast<std::int16_t>(2 * i), i % 2 == 0);
    return events;
  };
  for (const auto compression : {fb::CompressionType::None, fb::CompressionType::Zstd}) {
    const auto r = read_bytes(aedat4_file(compression, clean()), "clean.aedat4");
    ASSERT_EQ(r.events.size(), static_cast<std::size_t>(kEvents));
    EXPECT_EQ(r.events[40], (Event{1400, 40, 80, kOn}));
  }
  for (int at = 1; at < kEvents; ++at) {
    std::vector<fb::Event> back = clean();
    back[static_cast<std::size_t>(at)] =
        fb::Event(1000 + 10 * at - 15, static_cast<std::int16_t>(at),
                  static_cast<std::int16_t>(2 * at), at % 2 == 0);
    const auto r = read_bytes(aedat4_file(fb::CompressionType::None, back), "back.aedat4");
    ASSERT_EQ(r.events.size(), static_cast<std::size_t>(kEvents)) << at;
    EXPECT_EQ(r.events[static_cast<std::size_t>(at)].t_us, 1000 + 10 * (at - 1)) << at;
    EXPECT_EQ(r.counters.time_clamped, 1u) << at;
  }
  for (int at = 0; at < kEvents; ++at) {
    for (const bool column : {true, false}) {
      std::vector<fb::Event> off = clean();
      off[static_cast<std::size_t>(at)] =
          fb::Event(1000 + 10 * at, static_cast<std::int16_t>(column ? 640 : at),
                    static_cast<std::int16_t>(column ? 2 * at : 480), true);
      const auto r = read_bytes(aedat4_file(fb::CompressionType::None, off), "off.aedat4");
      ASSERT_EQ(r.events.size(), static_cast<std::size_t>(kEvents - 1)) << at;
      EXPECT_EQ(r.counters.events_outside_sensor, 1u) << at;
    }
    std::vector<fb::Event> odd_on = clean();
    const unsigned char two = 2;  // neither true nor false: read as ON
    std::memcpy(reinterpret_cast<unsigned char*>(&odd_on[static_cast<std::size_t>(at)]) + 12, &two,
                1);
    const auto r = read_bytes(aedat4_file(fb::CompressionType::None, odd_on), "on.aedat4");
    ASSERT_EQ(r.events.size(), static_cast<std::size_t>(kEvents)) << at;
    EXPECT_EQ(r.events[static_cast<std::size_t>(at)].polarity, kOn) << at;
  }
}

TEST(Aedat4, EventsWrittenFrameByFrameArePutBackInOrder) {
  // 500 us frames, each frame's events in pixel order: times go back within every frame.
  std::vector<fb::Event> written;
  std::vector<Event> sorted;
  for (int frame = 0; frame < 30; ++frame)
    for (int pixel = 0; pixel < 200; ++pixel) {
      const std::int64_t t = 1000 + frame * 500 + (pixel * 37) % 500;
      const auto x = static_cast<std::int16_t>(pixel % 64),
                 y = static_cast<std::int16_t>(pixel / 64);
      written.emplace_back(t, x, y, pixel % 2 == 0);
      sorted.push_back({t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                        static_cast<std::uint8_t>(pixel % 2 == 0 ? kOn : kOff)});
    }
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  for (const auto compression : {fb::CompressionType::None, fb::CompressionType::Zstd}) {
    for (const std::size_t batch : {std::size_t{64}, std::size_t{1000}, std::size_t{65536}}) {
      ReaderOptions options;
      options.reorder_us = 500;
      options.batch_events = batch;
      const auto r = read_bytes(aedat4_file(compression, written), "frames.aedat4", options);
      EXPECT_EQ(r.events, sorted) << batch;
      EXPECT_EQ(r.counters.time_clamped, 0u) << batch;
      EXPECT_GT(r.counters.time_reordered, 2000u) << batch;
    }
  }
  const auto clamped = read_bytes(aedat4_file(fb::CompressionType::None, written), "f.aedat4");
  EXPECT_NE(clamped.events, sorted);
  EXPECT_GT(clamped.counters.time_clamped, 2000u);
}

/// What a reader hands out batch by batch until the end or an error.
struct Reading {
  EventBuffer events;
  std::vector<Trigger> triggers;
  ReadCounters counters;
  std::string error;  // after the file's name
};

Reading read_batches(const std::filesystem::path& path, bool decompress_ahead) {
  ReaderOptions options;
  options.batch_events = 1000;
  options.decompress_ahead = decompress_ahead;
  Reading reading;
  try {
    const auto reader = open_event_reader(path, options);
    while (const auto batch = reader->next()) {
      reading.events.insert(reading.events.end(), batch->events.begin(), batch->events.end());
      reading.triggers.insert(reading.triggers.end(), batch->triggers.begin(),
                              batch->triggers.end());
    }
    reading.counters = reader->counters();
  } catch (const Error& e) {
    const std::string what = e.what();
    reading.error = what.substr(std::min(what.size(), what.find(path.filename().string())));
  }
  return reading;
}

/// The offsets of an AEDAT 4 file's packets, walked from the end of its header.
std::vector<std::size_t> aedat4_packet_offsets(const std::vector<std::uint8_t>& bytes) {
  std::vector<std::size_t> offsets;
  for (std::size_t at = 14 + 4 + load_le32(bytes.data() + 14); at + 8 <= bytes.size();
       at += 8 + load_le32(bytes.data() + at + 4)) {
    offsets.push_back(at);
  }
  return offsets;
}

TEST(Aedat4, DecompressingAheadChangesNothingButTheSpeed) {
  // Packets decompressed ahead on a helper thread must come out as without it: the same events,
  // triggers and counts, and an error in the file raised only after the events before it.
  test::TempDir dir;
  test::StreamShape shape;
  shape.count = 60000;
  const EventBuffer events = test::random_stream(5, shape);
  WriterOptions options;
  options.geometry = shape.geometry;
  options.aedat4_packet_events = 2000;  // 30 packets of events, and trigger packets between
  const auto writer = open_event_writer(dir / "clean.aedat4", FileFormat::kAedat4, options);
  std::vector<Trigger> triggers;
  for (std::int64_t t = 1000; t < events.back().t_us; t += 5000) triggers.push_back({t, 0, 1});
  writer->write_triggers(triggers);
  writer->write(events);
  writer->close();
  const std::vector<std::uint8_t> clean = test::read_file(dir / "clean.aedat4");
  const std::vector<std::size_t> packets = aedat4_packet_offsets(clean);
  ASSERT_GT(packets.size(), 30u);

  std::vector<std::uint8_t> bad_frame = clean;  // packet 12's LZ4 frame loses its magic number
  bad_frame[packets[12] + 8] ^= 0xFF;
  std::vector<std::uint8_t> truncated(clean.begin(),  // cut inside packet 20's header
                                      clean.begin() + static_cast<std::ptrdiff_t>(packets[20] + 5));
  std::vector<std::uint8_t> bad_size = clean;  // packet 16 states a negative size
  store_le32(bad_size.data() + packets[16] + 4, 0x80000000u);
  test::write_file(dir / "bad_frame.aedat4", bad_frame);
  test::write_file(dir / "truncated.aedat4", truncated);
  test::write_file(dir / "bad_size.aedat4", bad_size);

  for (const std::filesystem::path& file :
       {dir / "clean.aedat4", dir / "bad_frame.aedat4", dir / "truncated.aedat4",
        dir / "bad_size.aedat4", test::real_file("davis346-multistream.aedat4")}) {
    const Reading plain = read_batches(file, false);
    const Reading ahead = read_batches(file, true);
    const std::string name = file.filename().string();
    EXPECT_EQ(ahead.error, plain.error) << name;
    EXPECT_EQ(ahead.events.size(), plain.events.size()) << name;
    EXPECT_TRUE(ahead.events == plain.events) << name;
    EXPECT_TRUE(ahead.triggers == plain.triggers) << name;
    EXPECT_EQ(ahead.counters.packets, plain.counters.packets) << name;
    EXPECT_EQ(ahead.counters.trigger_packets, plain.counters.trigger_packets) << name;
    EXPECT_EQ(ahead.counters.frame_packets, plain.counters.frame_packets) << name;
    EXPECT_EQ(ahead.counters.imu_packets, plain.counters.imu_packets) << name;
    if (name == "clean.aedat4") {
      EXPECT_EQ(ahead.error, "");
      EXPECT_EQ(ahead.events.size(), events.size());
      EXPECT_GT(ahead.triggers.size(), 40u);
    } else if (name == "davis346-multistream.aedat4") {
      EXPECT_EQ(ahead.events.size(), 117667u);
    } else {
      // Some events came out before the error, and not all.
      EXPECT_NE(ahead.error, "") << name;
      EXPECT_GT(ahead.events.size(), 4000u) << name;
      EXPECT_LT(ahead.events.size(), 40000u) << name;
    }
  }
  EXPECT_NE(read_batches(dir / "bad_frame.aedat4", true).error.find("LZ4"), std::string::npos);
  EXPECT_NE(read_batches(dir / "truncated.aedat4", true).error.find("truncated"),
            std::string::npos);
}

TEST(Aedat4, TimesBeyondTheRepresentableRangeAreFormatErrors) {
  // Two int64 times whose difference overflows int64: refused with the packet's offset, not
  // compared by a subtraction that overflows.
  const std::vector<fb::Event> events{{6557241057451443083, 1, 2, true},
                                      {-9151314442816846848, 1, 2, true}};
  try {
    read_bytes(aedat4_file(fb::CompressionType::None, events), "huge.aedat4");
    FAIL() << "no error";
  } catch (const FormatError& error) {
    EXPECT_NE(std::string(error.what()).find("out of range"), std::string::npos) << error.what();
    EXPECT_TRUE(error.file().ends_with("huge.aedat4")) << error.file();
    ASSERT_TRUE(error.byte_offset().has_value());
    EXPECT_GT(*error.byte_offset(), 0u);
  }
  const std::vector<fb::Event> wide{{-(std::int64_t{1} << 59), 1, 2, true},
                                    {std::int64_t{1} << 59, 3, 4, false}};
  const auto r = read_bytes(aedat4_file(fb::CompressionType::None, wide), "wide.aedat4");
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[1].t_us, std::int64_t{1} << 59);
}

}  // namespace
}  // namespace evmocap::io
