#include <gtest/gtest.h>

#include <algorithm>
#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>
#include <random>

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
  EXPECT_EQ(r.counters.largest_backward_step_us, 1u);
}

TEST(TextReader, EventsWrittenOutOfOrderArePutBackInOrderWithinTheHorizon) {
  // Written frame by frame (500 us), each frame's events in pixel order.
  std::vector<Event> written;
  for (int frame = 0; frame < 40; ++frame)
    for (int pixel = 0; pixel < 300; ++pixel)
      written.push_back({frame * 500 + (pixel * 37) % 500, static_cast<std::uint16_t>(pixel % 64),
                         static_cast<std::uint16_t>(pixel / 64),
                         static_cast<std::uint8_t>(pixel % 2)});
  std::string text;
  for (const Event& e : written)
    text += std::to_string(e.t_us) + " " + std::to_string(e.x) + " " + std::to_string(e.y) + " " +
            std::to_string(e.polarity) + "\n";
  std::int64_t newest_us = 0;
  std::uint64_t largest_step_us = 0;  // the most an event lies behind the newest before it
  for (const Event& e : written) {
    newest_us = std::max(newest_us, e.t_us);
    largest_step_us = std::max(largest_step_us, static_cast<std::uint64_t>(newest_us - e.t_us));
  }
  std::vector<Event> sorted = written;
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  for (const std::size_t batch : {std::size_t{64}, std::size_t{1000}, std::size_t{65536}}) {
    ReaderOptions options;
    options.reorder_us = 600;
    options.batch_events = batch;  // events kept back across batches, and more than one holds
    const auto r = read_text(text, options);
    EXPECT_EQ(r.events, sorted) << batch;
    EXPECT_EQ(r.counters.time_clamped, 0u) << batch;
    EXPECT_GT(r.counters.time_reordered, 5000u) << batch;
    EXPECT_EQ(r.counters.largest_backward_step_us, largest_step_us) << batch;
  }
  // Without it, every step back is clamped.
  const auto clamped = read_text(text);
  EXPECT_TRUE(std::is_sorted(clamped.events.begin(), clamped.events.end(),
                             [](const Event& a, const Event& b) { return a.t_us < b.t_us; }));
  EXPECT_NE(clamped.events, sorted);
  EXPECT_GT(clamped.counters.time_clamped, 5000u);
  // A step back beyond the horizon is clamped, beyond max_backward_step_us an error.
  ReaderOptions options;
  options.reorder_us = 100;
  const auto beyond = read_text("1000 1 2 1\n950 1 2 1\n800 1 2 1\n1001 1 2 1\n", options);
  ASSERT_EQ(beyond.events.size(), 4u);
  EXPECT_EQ(beyond.events[0].t_us, 950);
  EXPECT_EQ(beyond.events[1].t_us, 1000);
  EXPECT_EQ(beyond.events[2].t_us, 1000);  // 800: 200 us back, clamped
  EXPECT_EQ(beyond.counters.time_reordered, 1u);
  EXPECT_EQ(beyond.counters.time_clamped, 1u);
  EXPECT_EQ(beyond.counters.largest_backward_step_us, 200u);
  options.max_backward_step_us = 150;
  EXPECT_THROW(read_text("1000 1 2 1\n800 1 2 1\n", options), FormatError);
}

TEST(TextReader, PuttingBackInOrderIsNotForPropheseeRawFiles) {
  ReaderOptions options;
  options.reorder_us = 100;
  EXPECT_THROW(static_cast<void>(
                   read_all_events(test::real_file("prophesee-gen3-sparklers.evt2.raw"), options)),
               ConfigError);
  // Nor for EVT 3.0 inside a ROS bag; its libcaer messages can.
  EXPECT_THROW(
      static_cast<void>(read_all_events(test::real_file("ros1-eventpacket-evt3.bag"), options)),
      ConfigError);
  EXPECT_GT(
      read_all_events(test::real_file("ros2-eventpacket-libcaer.mcap"), options).events.size(), 0u);
  options.reorder_us = -1;
  EXPECT_THROW(read_text("1 1 1 1\n", options), ConfigError);
}

/// Random lines of every shape the reader accepts: separators of spaces, tabs and commas,
/// 1 to 9 fraction digits, leading zeros, signed polarities, CRLF, comments, trailing blanks.
std::string varied_text(std::mt19937& rng, bool seconds, int lines) {
  const auto pick = [&](int n) { return static_cast<int>(rng() % static_cast<unsigned>(n)); };
  const auto separator = [&] {
    static const char* const kSeparators[] = {" ", " ", " ", "\t", ",", "  ", " ,", "\t\t"};
    return std::string(kSeparators[pick(8)]);
  };
  const auto coordinate = [&] {
    std::string text = std::to_string(pick(10) == 0 ? pick(65536) : pick(1280));
    if (pick(10) == 0) text = std::string(static_cast<std::size_t>(1 + pick(3)), '0') + text;
    return text;
  };
  std::string text;
  std::uint64_t t_us = static_cast<std::uint64_t>(pick(3) == 0 ? pick(1000000) : 1468940293000000);
  for (int i = 0; i < lines; ++i) {
    if (pick(40) == 0) text += pick(2) == 0 ? "# comment\n" : "\n";
    t_us += static_cast<std::uint64_t>(pick(4) == 0 ? 0 : pick(2000));
    std::string time;
    if (seconds) {
      const int fraction_digits = 1 + pick(9);
      // Fewer than 6 digits: move the time up to what they can say, so it never goes back.
      std::uint64_t step = 1;
      for (int d = fraction_digits; d < 6; ++d) step *= 10;
      t_us = (t_us + step - 1) / step * step;
      std::string fraction = std::to_string(t_us % 1000000);
      fraction = std::string(6 - fraction.size(), '0') + fraction;
      fraction.resize(static_cast<std::size_t>(fraction_digits), '0');
      if (fraction_digits > 6) {
        for (int d = 6; d < fraction_digits; ++d) fraction[static_cast<std::size_t>(d)] = '5';
      }
      time = std::to_string(t_us / 1000000) + "." + fraction;
    } else {
      time = std::to_string(t_us);
    }
    static const char* const kPolarities[] = {"0", "1", "0", "1", "-1", "+1"};
    text += (pick(30) == 0 ? " " : "") + time + separator() + coordinate() + separator() +
            coordinate() + separator() + kPolarities[pick(6)];
    if (pick(20) == 0) text += pick(2) == 0 ? " " : "\t ";
    text += pick(15) == 0 ? "\r\n" : "\n";
  }
  return text;
}

void expect_same_reading(const std::string& text, const std::string& what) {
  ReaderOptions plain;
  plain.simd = false;
  std::string fast_error = "no error", plain_error = "no error";
  EventRecording fast, reference;
  try {
    fast = read_text(text);
  } catch (const FormatError& e) {
    fast_error = e.what();
  }
  try {
    reference = read_text(text, plain);
  } catch (const FormatError& e) {
    plain_error = e.what();
  }
  // Each reading has its own temporary folder: compare what follows the file name.
  const auto message = [](const std::string& error) {
    return error.substr(std::min(error.size(), error.find("events.txt")));
  };
  ASSERT_EQ(message(fast_error), message(plain_error)) << what;
  ASSERT_EQ(fast.events.size(), reference.events.size()) << what;
  for (std::size_t i = 0; i < fast.events.size(); ++i) {
    ASSERT_EQ(fast.events[i], reference.events[i]) << what << ", event " << i;
  }
  EXPECT_EQ(fast.counters.events_outside_sensor, reference.counters.events_outside_sensor) << what;
  EXPECT_EQ(fast.counters.time_clamped, reference.counters.time_clamped) << what;
  EXPECT_EQ(fast.counters.largest_backward_step_us, reference.counters.largest_backward_step_us)
      << what;
  EXPECT_EQ(fast.counters.first_problem_offset, reference.counters.first_problem_offset) << what;
}

TEST(TextReader, FastAndPlainLineParsersAgreeOnEveryLineShape) {
  std::mt19937 rng(7);
  for (int round = 0; round < 12; ++round) {
    const bool seconds = round % 2 == 0;
    const std::string text = "1280 1280\n" + varied_text(rng, seconds, 4000);
    expect_same_reading(text, "round " + std::to_string(round));
    ReaderOptions plain;
    plain.simd = false;
    EXPECT_GT(read_text(text, plain).events.size(), 2800u);
  }
}

TEST(TextReader, FastAndPlainLineParsersGiveTheSameErrors) {
  const char* const kBadLines[] = {
      "1.000300 3 x 0",  "1.000300 3 4 7",    "1.000300 3 4 1 9", "1.000300 3 70000 1",
      "1.000300 3 4",    "1.000300 3 4 1,",   "1.0003 3 4 11",    "1.000300 3.5 4 1",
      "0.000001 3 4 1",  "1.000300 3 4 1\r1", "1.0003\t3 4 \x80", "1..0003 3 4 1",
      "1.000300 -3 4 1", "1.000300 3 4 2",    "1.000300 3  4 01", "100003 3 4 1",
      "1.000300\r3 4 1",
  };
  for (const char* bad : kBadLines) {
    const std::string text =
        "0.5 1 1 1\n1.0002 1 1 1\n" + std::string(bad) + "\n" + "1.0004 1 1 1\n";
    expect_same_reading(text, bad);
    expect_same_reading(text + std::string(60, '\n'), std::string(bad) + " (padded)");
  }
  std::string micro = "100 1 1 1\n200 1 1 1\n300.5 1 1 1\n";
  expect_same_reading(micro + std::string(60, '\n'), "a fraction among microseconds");
}

}  // namespace
}  // namespace evmocap::io
