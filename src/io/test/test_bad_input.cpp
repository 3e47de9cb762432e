// Bad input never crashes or hangs: it ends in a FormatError naming the file and a byte offset,
// or, where the format allows, in counted skips.

#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/event_writer.hpp>
#include <random>

#include "test_builders.hpp"

namespace evmocap::io {
namespace {

using test::TempDir;

/// Reads a whole file; returns the error, or nullopt when it read to the end.
std::optional<FormatError> try_read(const std::filesystem::path& path,
                                    std::size_t* events = nullptr) {
  try {
    const EventRecording r = read_all_events(path);
    if (events != nullptr) *events = r.events.size();
    return std::nullopt;
  } catch (const FormatError& e) {
    return e;
  }
}

/// A small valid file of each writable format, plus the real recordings of the other formats.
std::vector<std::filesystem::path> sample_files(const TempDir& dir) {
  test::StreamShape shape;
  shape.count = 3000;
  shape.geometry = SensorGeometry{346, 260};
  const EventBuffer events = test::random_stream(42, shape);
  std::vector<std::filesystem::path> files;
  WriterOptions options;
  options.geometry = shape.geometry;
  options.aedat4_packet_events = 500;
  for (const auto& [name, format] :
       std::vector<std::pair<std::string, FileFormat>>{{"s.txt", FileFormat::kText},
                                                       {"s3.raw", FileFormat::kEvt3},
                                                       {"s2.raw", FileFormat::kEvt2},
                                                       {"s.dat", FileFormat::kDat},
                                                       {"s.aedat4", FileFormat::kAedat4},
                                                       {"s.aedat", FileFormat::kAedat2}}) {
    const auto writer = open_event_writer(dir / name, format, options);
    writer->write(events);
    writer->close();
    files.push_back(dir / name);
  }
  for (const char* real : {"ros1-eventpacket-evt3.bag", "ros2-eventpacket-libcaer.mcap"}) {
    files.push_back(test::real_file(real));
  }
  return files;
}

TEST(BadInput, EmptyFilesAreErrorsAtByteZero) {
  TempDir dir;
  for (const char* name :
       {"e.raw", "e.aedat4", "e.bag", "e.txt", "e.dat", "e.mcap", "e.db3", "e.aedat"}) {
    test::write_file(dir / name, std::string());
    const auto error = try_read(dir / name);
    ASSERT_TRUE(error) << name;
    EXPECT_EQ(error->file(), (dir / name).string());
    EXPECT_EQ(error->byte_offset(), 0u);
    EXPECT_NE(std::string(error->what()).find("empty file"), std::string::npos);
  }
}

TEST(BadInput, WrongMagicOrGarbageIsAnError) {
  TempDir dir;
  std::mt19937_64 rng(9);
  std::vector<std::uint8_t> garbage(4096);
  for (auto& b : garbage) b = static_cast<std::uint8_t>(rng());
  garbage[0] = 0xFF;  // no magic can start like this
  for (const char* name : {"g.raw", "g.aedat4", "g.bag", "g.dat", "g.mcap", "g.bin"}) {
    test::write_file(dir / name, garbage);
    EXPECT_TRUE(try_read(dir / name)) << name;
  }
  test::write_file(dir / "m.aedat4", std::string("#!AER-DAT4.0\r\n\xff\xff\xff\x7f"));
  const auto error = try_read(dir / "m.aedat4");
  ASSERT_TRUE(error);
  EXPECT_EQ(error->byte_offset(), 14u);
  test::write_file(dir / "v.bag", std::string("#ROSBAG V1.2\nxxxx"));
  EXPECT_TRUE(try_read(dir / "v.bag"));
}

TEST(BadInput, TruncationAnywhereIsAnErrorOrAShorterRead) {
  TempDir dir;
  for (const auto& file : sample_files(dir)) {
    const std::vector<std::uint8_t> bytes = test::read_file(file);
    std::size_t full = 0;
    ASSERT_FALSE(try_read(file, &full)) << file;
    for (int i = 1; i < 40; ++i) {
      const std::size_t cut = bytes.size() * static_cast<std::size_t>(i) / 40;
      const auto path = dir / ("cut-" + file.filename().string());
      test::write_file(path, std::vector<std::uint8_t>(
                                 bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(cut)));
      std::size_t events = 0;
      const auto error = try_read(path, &events);
      if (error) {
        EXPECT_EQ(error->file(), path.string());
        if (file.extension() != ".db3") {
          EXPECT_TRUE(error->byte_offset().has_value()) << error->what();
        }
      } else {
        EXPECT_LE(events, full) << path << " cut at " << cut;
      }
    }
  }
}

TEST(BadInput, RandomByteFlipsNeverCrash) {
  TempDir dir;
  std::mt19937_64 rng(17);
  for (const auto& file : sample_files(dir)) {
    const std::vector<std::uint8_t> original = test::read_file(file);
    for (int trial = 0; trial < 30; ++trial) {
      std::vector<std::uint8_t> bytes = original;
      std::uniform_int_distribution<std::size_t> where(std::min<std::size_t>(64, bytes.size() - 1),
                                                       bytes.size() - 1);
      for (int k = 0; k < 1 + trial; ++k) bytes[where(rng)] = static_cast<std::uint8_t>(rng());
      const auto path = dir / ("flip-" + file.filename().string());
      test::write_file(path, bytes);
      const auto error = try_read(path);
      if (error) {
        EXPECT_FALSE(std::string(error->what()).empty());
      }
    }
  }
}

TEST(BadInput, CorruptLz4AndZstdFramesAreErrorsAtThePacket) {
  TempDir dir;
  WriterOptions options;
  options.geometry = SensorGeometry{64, 64};
  options.aedat4_packet_events = 100;
  EventBuffer events;
  for (int i = 0; i < 1000; ++i)
    events.push_back(Event{i, static_cast<std::uint16_t>(i % 64), 3, kOn});
  const auto writer = open_event_writer(dir / "ok.aedat4", FileFormat::kAedat4, options);
  writer->write(events);
  writer->close();
  std::vector<std::uint8_t> bytes = test::read_file(dir / "ok.aedat4");
  // The first packet follows the header: locate it and damage its LZ4 block data.
  const std::size_t header_end = 14 + 4 + load_le32(bytes.data() + 14);
  for (std::size_t i = header_end + 8 + 12; i < header_end + 8 + 40; ++i) bytes[i] ^= 0x5A;
  test::write_file(dir / "bad.aedat4", bytes);
  const auto error = try_read(dir / "bad.aedat4");
  ASSERT_TRUE(error);
  EXPECT_EQ(error->byte_offset(), header_end);
  // A damaged zstd chunk in an MCAP file.
  std::vector<std::uint8_t> mcap = test::mcap_file(true);
  const std::uint8_t zstd_magic[4] = {0x28, 0xB5, 0x2F, 0xFD};
  const auto frame = std::search(mcap.begin(), mcap.end(), zstd_magic, zstd_magic + 4);
  ASSERT_NE(frame, mcap.end());
  for (auto p = frame + 20; p < frame + 60; ++p) *p ^= 0xA5;
  test::write_file(dir / "bad.mcap", mcap);
  const auto mcap_error = try_read(dir / "bad.mcap");
  ASSERT_TRUE(mcap_error);
  EXPECT_NE(std::string(mcap_error->what()).find("ZSTD"), std::string::npos) << mcap_error->what();
}

TEST(BadInput, LargeBackwardTimeStepsAreErrorsWithOffsets) {
  TempDir dir;
  test::write_file(dir / "back.txt",
                   std::string("0.100000 1 1 1\n0.200000 1 1 1\n0.150000 1 1 1\n"));
  const auto text = try_read(dir / "back.txt");
  ASSERT_TRUE(text);
  EXPECT_EQ(text->byte_offset(), 30u);
  test::Bytes evt2;
  evt2.text("% evt 2.0\n% geometry 64x64\n% end\n");
  evt2.u32(0x80000000u | 1000u).u32(0x10000000u).u32(0x80000000u | 500u).u32(0x10000000u);
  test::write_file(dir / "back.raw", evt2.data);
  const auto raw = try_read(dir / "back.raw");
  ASSERT_TRUE(raw);
  EXPECT_NE(std::string(raw->what()).find("time goes backwards"), std::string::npos);
}

TEST(BadInput, CoordinatesOutsideTheSensorAreCountedSkips) {
  TempDir dir;
  test::write_file(dir / "out.txt",
                   std::string("64 64\n0.1 10 10 1\n0.2 64 10 1\n0.3 10 64 0\n0.4 63 63 0\n"));
  const EventRecording r = read_all_events(dir / "out.txt");
  EXPECT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.counters.events_outside_sensor, 2u);
  EXPECT_EQ(r.counters.first_problem_offset, 18u);  // the line "0.2 64 10 1"
}

TEST(BadInput, InputsFuzzingOnceBrokeReadCleanly) {
  // Each file here once made a reader misbehave under the sanitizers (see fuzz/).
  std::size_t checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(
           std::filesystem::path(EVMOCAP_TEST_DATA_DIR) / "fuzz-regressions")) {
    ReaderOptions options;
    options.format = format_from_extension(entry.path());
    ASSERT_TRUE(options.format) << entry.path();
    try {
      static_cast<void>(read_all_events(entry.path(), options));
    } catch (const FormatError&) {
    }
    ++checked;
  }
  EXPECT_GE(checked, 1u);
}

}  // namespace
}  // namespace evmocap::io
