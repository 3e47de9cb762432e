#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>

#include "test_support.hpp"

namespace evmocap::io {
namespace {

EventRecording read_text(const std::string& text, ReaderOptions options = {}) {
  test::TempDir dir;
  test::write_file(dir / "events.txt", text);
  return read_all_events(dir / "events.txt", options);
}

std::string error_of(const std::string& text) {
  try {
    read_text(text);
  } catch (const FormatError& e) {
    return e.what();
  }
  return "no error";
}

TEST(TextReader, SecondsAreConvertedExactlyToMicroseconds) {
  const auto r =
      read_text("0.000001 1 2 1\n1468940293.951359000 3 4 0\n1468940293.9513595 5 6 1\n");
  ASSERT_EQ(r.events.size(), 3u);
  EXPECT_EQ(r.events[0], (Event{1, 1, 2, kOn}));
  EXPECT_EQ(r.events[1], (Event{1468940293951359, 3, 4, kOff}));
  EXPECT_EQ(r.events[2].t_us, 1468940293951360);  // half rounds up
}

TEST(TextReader, IntegerTimesAreMicroseconds) {
  const auto r = read_text("100 1 2 1\n250 3 4 0\n");
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[0].t_us, 100);
  EXPECT_EQ(r.events[1].t_us, 250);
}

TEST(TextReader, AcceptsSignedPolaritySeparatorsCommentsAndCrlf) {
  const auto r =
      read_text("# t x y p\n\n0.5,10,20,-1\r\n0.6\t11\t21\t+1\n 0.7  12  22  1  \n1e0 13 23 0\n");
  ASSERT_EQ(r.events.size(), 4u);
  EXPECT_EQ(r.events[0], (Event{500000, 10, 20, kOff}));
  EXPECT_EQ(r.events[1], (Event{600000, 11, 21, kOn}));
  EXPECT_EQ(r.events[2], (Event{700000, 12, 22, kOn}));
  EXPECT_EQ(r.events[3], (Event{1000000, 13, 23, kOff}));
}

TEST(TextReader, FirstLineOfTwoIntegersIsTheGeometry) {
  const auto r = read_text("240 180\n0.1 239 179 1\n0.2 240 0 1\n");
  ASSERT_TRUE(r.info.geometry);
  EXPECT_EQ(*r.info.geometry, (SensorGeometry{240, 180}));
  EXPECT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.counters.events_outside_sensor, 1u);
}

TEST(TextReader, LastLineWithoutNewline) {
  const auto r = read_text("0.1 1 2 1\n0.2 3 4 0");
  EXPECT_EQ(r.events.size(), 2u);
}

TEST(TextReader, ManyLinesAcrossBufferBoundaries) {
  std::string text;
  for (int i = 0; i < 200000; ++i)
    text +=
        std::to_string(i) + " " + std::to_string(i % 640) + " 7 " + std::to_string(i % 2) + "\n";
  ReaderOptions options;
  options.batch_events = 1000;
  const auto r = read_text(text, options);
  ASSERT_EQ(r.events.size(), 200000u);
  for (int i = 0; i < 200000; ++i) {
    ASSERT_EQ(r.events[static_cast<std::size_t>(i)],
              (Event{i, static_cast<std::uint16_t>(i % 640), 7, static_cast<std::uint8_t>(i % 2)}));
  }
}

TEST(TextReader, ErrorsNameTheLineAndByte) {
  EXPECT_EQ(
      error_of("0.1 1 2 1\n0.2 3 x 0\n")
              .find("line 2: y must be a non-negative integer at byte 10") != std::string::npos,
      true)
      << error_of("0.1 1 2 1\n0.2 3 x 0\n");
  EXPECT_NE(error_of("0.1 1 2 1\n0.2 3 4 7\n").find("line 2: polarity"), std::string::npos);
  EXPECT_NE(error_of("0.1 1 2 1 9\n").find("unexpected text after the polarity"),
            std::string::npos);
  EXPECT_NE(error_of("0.1 1 70000 1\n").find("exceeds 65535"), std::string::npos);
  EXPECT_NE(error_of("0.1 1 2\n").find("missing polarity"), std::string::npos);
  EXPECT_NE(error_of("100 1 2 1\n100.5 1 2 1\n").find("not an integer"), std::string::npos);
  EXPECT_NE(error_of("0.2 1 2 1\n0.1 1 2 1\n").find("time goes backwards by 100000 us"),
            std::string::npos);
}

TEST(TextReader, SmallBackwardStepsAreClampedAndCounted) {
  const auto r = read_text("1000 1 2 1\n999 1 2 1\n1001 1 2 1\n");
  ASSERT_EQ(r.events.size(), 3u);
  EXPECT_EQ(r.events[1].t_us, 1000);
  EXPECT_EQ(r.counters.time_clamped, 1u);
}

}  // namespace
}  // namespace evmocap::io
