#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/byte_reader.hpp>
#include <evmocap/io/file_format.hpp>
#include <numeric>

#include "test_support.hpp"

namespace evmocap::io {
namespace {

std::vector<std::uint8_t> counting_bytes(std::size_t n) {
  std::vector<std::uint8_t> bytes(n);
  for (std::size_t i = 0; i < n; ++i) bytes[i] = static_cast<std::uint8_t>(i * 7 + 3);
  return bytes;
}

TEST(ByteReader, FileAndMemoryReadTheSameBytesAcrossWindows) {
  const std::vector<std::uint8_t> bytes = counting_bytes(3'500'000);  // several 1 MiB windows
  test::TempDir dir;
  test::write_file(dir / "f.bin", bytes);
  for (const bool from_file : {true, false}) {
    ByteReader reader =
        from_file ? ByteReader::open_file(dir / "f.bin") : ByteReader::from_memory(bytes, "mem");
    EXPECT_EQ(reader.size(), bytes.size());
    std::vector<std::uint8_t> seen;
    std::size_t step = 1;
    while (!reader.at_end()) {
      const auto window = reader.peek(step);
      ASSERT_FALSE(window.empty());
      ASSERT_EQ(window.size(), std::min(step, static_cast<std::size_t>(reader.remaining())));
      seen.insert(seen.end(), window.begin(), window.end());
      reader.consume(window.size());
      step = step * 3 % 300000 + 1;
    }
    EXPECT_EQ(seen, bytes);
  }
}

TEST(ByteReader, SeekSkipAndLittleEndianReads) {
  const std::vector<std::uint8_t> bytes = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  ByteReader reader = ByteReader::from_memory(bytes, "mem");
  EXPECT_EQ(reader.read_le<std::uint32_t>("word"), 0x04030201u);
  reader.skip(2, "gap");
  EXPECT_EQ(reader.offset(), 6u);
  EXPECT_EQ(reader.read_le<std::uint16_t>("half"), 0x0807u);
  reader.seek(1);
  EXPECT_EQ(reader.read_le<std::uint8_t>("byte"), 2u);
}

TEST(ByteReader, ShortReadsAreFormatErrorsAtTheirOffset) {
  const std::vector<std::uint8_t> bytes = {1, 2, 3};
  ByteReader reader = ByteReader::from_memory(bytes, "tiny.bin");
  reader.skip(1, "x");
  try {
    static_cast<void>(reader.read_le<std::uint32_t>("packet header"));
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_STREQ(e.what(), "tiny.bin: truncated packet header: needs 4 bytes, 2 left at byte 1");
  }
  EXPECT_THROW(reader.skip(10, "payload"), FormatError);
  EXPECT_THROW(static_cast<void>(reader.read_line(2, "header")), FormatError);
}

TEST(ByteReader, ReadLineDropsCarriageReturn) {
  const std::string text = "% one\r\n% two\nrest";
  ByteReader reader =
      ByteReader::from_memory(std::span<const std::uint8_t>(
                                  reinterpret_cast<const std::uint8_t*>(text.data()), text.size()),
                              "t");
  EXPECT_EQ(reader.read_line(100, "line"), "% one");
  EXPECT_EQ(reader.read_line(100, "line"), "% two");
  EXPECT_EQ(reader.offset(), 13u);
}

TEST(ByteReader, MissingFilesAndDirectoriesAreIoErrors) {
  EXPECT_THROW(static_cast<void>(ByteReader::open_file("/nonexistent/file.raw")), IoError);
  EXPECT_THROW(static_cast<void>(ByteReader::open_file("/tmp")), IoError);
}

std::optional<FileFormat> detect(const std::string& head, const std::string& name) {
  return detect_format(std::span<const std::uint8_t>(
                           reinterpret_cast<const std::uint8_t*>(head.data()), head.size()),
                       name);
}

TEST(FileFormat, DetectsByContentBeforeExtension) {
  EXPECT_EQ(detect("#!AER-DAT4.0\r\n....", "x.bin"), FileFormat::kAedat4);
  EXPECT_EQ(detect("#!AER-DAT3.1\r\n", "x"), FileFormat::kAedat3);
  EXPECT_EQ(detect("#!AER-DAT2.0\r\n", "x.txt"), FileFormat::kAedat2);
  EXPECT_EQ(detect("#ROSBAG V2.0\n", "x"), FileFormat::kRosbag1);
  EXPECT_EQ(detect(std::string("SQLite format 3\0", 16), "x"), FileFormat::kRosbag2Sqlite);
  EXPECT_EQ(detect("\x89MCAP0\r\n", "x"), FileFormat::kRosbag2Mcap);
  EXPECT_EQ(detect("% evt 2.0\n% plugin_name hal_plugin_gen3_fx3\n", "x.raw"), FileFormat::kEvt2);
  EXPECT_EQ(detect("% format EVT21;endianness=legacy\n", "x.raw"), FileFormat::kEvt21);
  EXPECT_EQ(detect("% evt 3.0\n", "x.dat"), FileFormat::kEvt3);
  EXPECT_EQ(detect("% Data file containing CD events\n% Version 2\n", "x.raw"), FileFormat::kDat);
  EXPECT_EQ(detect("0.000001 1 2 1\n0.000002 3 4 0\n", "events"), FileFormat::kText);
  EXPECT_EQ(detect("640 480\n100 1 2 1\n", "events"), FileFormat::kText);
  EXPECT_FALSE(detect("% date 2020\n", "x.raw"));  // a RAW header without its encoding
  EXPECT_FALSE(detect("\x01\x02\x03", "x.raw"));
  EXPECT_EQ(to_string(FileFormat::kRosbag2Sqlite), "rosbag2");
  EXPECT_EQ(format_from_name("raw"), FileFormat::kEvt3);
  EXPECT_EQ(format_from_extension("a/b.AEDAT4"), FileFormat::kAedat4);
}

}  // namespace
}  // namespace evmocap::io
