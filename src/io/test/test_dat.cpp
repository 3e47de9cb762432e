// Prophesee DAT: new-style and old-style (N-CARS) headers, the 32-bit time wrap.

#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>

#include "test_support.hpp"

namespace evmocap::io {
namespace {

using test::Bytes;

void record(Bytes& b, std::uint32_t t, std::uint32_t x, std::uint32_t y, std::uint32_t p) {
  b.u32(t).u32(x | y << 14 | p << 28);
}

EventRecording read_dat(const Bytes& b, const ReaderOptions& options = {}) {
  test::TempDir dir;
  test::write_file(dir / "f.dat", b.data);
  return read_all_events(dir / "f.dat", options);
}

TEST(Dat, NewStyleHeaderWithGeometry) {
  Bytes b;
  b.text(
      "% Data file containing CD events.\n% Version 2\n% Date 2020-01-01 10:00:00\n% Height 480\n% "
      "Width 640\n");
  b.u8(0x0C).u8(8);
  record(b, 10, 639, 479, 1);
  record(b, 20, 0, 0, 0);
  record(b, 30, 640, 0, 1);  // off the sensor
  const EventRecording r = read_dat(b);
  EXPECT_EQ(*r.info.geometry, (SensorGeometry{640, 480}));
  EXPECT_EQ(r.info.recording_date, "2020-01-01 10:00:00");
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[0], (Event{10, 639, 479, kOn}));
  EXPECT_EQ(r.events[1], (Event{20, 0, 0, kOff}));
  EXPECT_EQ(r.counters.events_outside_sensor, 1u);
}

TEST(Dat, OldStyleNcarsHeaderHasNoGeometry) {
  Bytes b;
  b.text(
      "% Data file containing N9Chronocam7Event2dE events.\n% Version 2\n% Date 2017-05-10 "
      "15:00:00\n");
  b.u8(0x00).u8(8);
  record(b, 5, 100, 90, 1);
  const EventRecording r = read_dat(b);
  EXPECT_FALSE(r.info.geometry.has_value());
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0], (Event{5, 100, 90, kOn}));
}

TEST(Dat, WithoutAVersionLineThereAreNoTypeAndSizeBytes) {
  Bytes b;
  b.text("% Data file containing N9Chronocam7Event2dE events.\n");
  record(b, 7, 1, 2, 0);
  record(b, 8, 3, 4, 1);
  const EventRecording r = read_dat(b);
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[1], (Event{8, 3, 4, kOn}));
}

TEST(Dat, The32BitCounterIsUnwrapped) {
  Bytes b;
  b.text("% Version 2\n% Width 64\n% Height 64\n");
  b.u8(0x0C).u8(8);
  record(b, 0xFFFFFFF0u, 1, 1, 1);
  record(b, 0x00000010u, 1, 1, 1);
  const EventRecording r = read_dat(b);
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[1].t_us, (std::int64_t{1} << 32) + 0x10);
}

TEST(Dat, UnsupportedEventTypesAndSizesAreErrors) {
  Bytes trigger;
  trigger.text("% Version 2\n").u8(0x0E).u8(8);
  try {
    static_cast<void>(read_dat(trigger));
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("unsupported DAT event type 14"), std::string::npos)
        << e.what();
    EXPECT_EQ(e.byte_offset(), 12u);
  }
  Bytes size;
  size.text("% Version 2\n").u8(0x0C).u8(16);
  EXPECT_THROW(static_cast<void>(read_dat(size)), FormatError);
}

TEST(Dat, EventsOutOfOrderWithinTheHorizonArePutBackInOrder) {
  Bytes b;
  b.text("% Data file containing CD events.\n% Version 2\n% Height 480\n% Width 640\n");
  b.u8(0x0C).u8(8);
  for (const std::uint32_t t : {100u, 300u, 200u, 250u, 400u, 390u, 50u, 500u})
    record(b, t, t % 640, 1, 1);
  ReaderOptions options;
  options.reorder_us = 150;
  const EventRecording r = read_dat(b, options);
  std::vector<std::int64_t> times;
  for (const Event& e : r.events) times.push_back(e.t_us);
  ASSERT_EQ(times.size(), 8u);
  // 50 is 350 us behind the newest (400): beyond the horizon, clamped to 400.
  EXPECT_EQ(times, (std::vector<std::int64_t>{100, 200, 250, 300, 390, 400, 400, 500}));
  EXPECT_EQ(r.events[3].x, 300u);
  EXPECT_EQ(r.counters.time_reordered, 3u);
  EXPECT_EQ(r.counters.time_clamped, 1u);
}

}  // namespace
}  // namespace evmocap::io
