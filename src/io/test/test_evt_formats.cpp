// Prophesee RAW (EVT 2.0, 2.1, 3.0) decoding on hand-built word streams.

#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/core/event_slicing.hpp>
#include <evmocap/io/event_reader.hpp>
#include <random>

#include "test_support.hpp"

namespace evmocap::io {
namespace {

using test::Bytes;

EventRecording read_raw(const std::string& header, const Bytes& body, ReaderOptions options = {}) {
  test::TempDir dir;
  Bytes file;
  file.text(header).bytes(body.data);
  test::write_file(dir / "f.raw", file.data);
  return read_all_events(dir / "f.raw", options);
}

constexpr const char* kEvt3Vga = "% evt 3.0\n% format EVT3;height=480;width=640\n% end\n";

// EVT 3.0 words.
std::uint16_t time_high(std::uint32_t v) {
  return static_cast<std::uint16_t>(0x8000 | v);
}
std::uint16_t time_low(std::uint32_t v) {
  return static_cast<std::uint16_t>(0x6000 | v);
}
std::uint16_t addr_y(std::uint32_t y) {
  return static_cast<std::uint16_t>(0x0000 | y);
}
std::uint16_t addr_x(std::uint32_t x, std::uint32_t p) {
  return static_cast<std::uint16_t>(0x2000 | p << 11 | x);
}
std::uint16_t vect_base_x(std::uint32_t x, std::uint32_t p) {
  return static_cast<std::uint16_t>(0x3000 | p << 11 | x);
}
std::uint16_t vect_12(std::uint32_t mask) {
  return static_cast<std::uint16_t>(0x4000 | mask);
}
std::uint16_t vect_8(std::uint32_t mask) {
  return static_cast<std::uint16_t>(0x5000 | mask);
}

TEST(Evt3, DecodesSingleAndVectorEvents) {
  Bytes b;
  b.u16(addr_x(5, 1));  // before any time word: dropped
  b.u16(time_high(1)).u16(time_low(0x10)).u16(addr_y(7)).u16(addr_x(100, 1)).u16(addr_x(101, 0));
  b.u16(vect_base_x(200, 1)).u16(vect_12(0b100000000001)).u16(vect_8(0b10000001));
  const auto r = read_raw(kEvt3Vga, b);
  const std::int64_t t = (1 << 12) | 0x10;
  ASSERT_EQ(r.events.size(), 6u);
  EXPECT_EQ(r.events[0], (Event{t, 100, 7, kOn}));
  EXPECT_EQ(r.events[1], (Event{t, 101, 7, kOff}));
  EXPECT_EQ(r.events[2], (Event{t, 200, 7, kOn}));
  EXPECT_EQ(r.events[3], (Event{t, 211, 7, kOn}));
  EXPECT_EQ(r.events[4], (Event{t, 212, 7, kOn}));  // VECT_8 continues at base + 12
  EXPECT_EQ(r.events[5], (Event{t, 219, 7, kOn}));
  EXPECT_EQ(r.counters.events_before_time_base, 1u);
}

TEST(Evt3, TimeHighDroppingByHalfTheRangeIsALoop) {
  Bytes b;
  b.u16(time_high(4095)).u16(time_low(4095)).u16(addr_y(0)).u16(addr_x(1, 1));
  b.u16(time_high(0)).u16(time_low(1)).u16(addr_x(2, 1));
  const auto r = read_raw(kEvt3Vga, b);
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[0].t_us, (4095 << 12) | 4095);
  EXPECT_EQ(r.events[1].t_us, (std::int64_t{1} << 24) | 1);
}

TEST(Evt3, TimeLowGoingBackIsNeverALoop) {
  // Real data has small TIME_LOW steps backwards; they must not add 2^24 µs.
  Bytes b;
  b.u16(time_high(3)).u16(time_low(500)).u16(addr_y(0)).u16(addr_x(1, 1));
  b.u16(time_low(498)).u16(addr_x(2, 1)).u16(time_low(501)).u16(addr_x(3, 1));
  const auto r = read_raw(kEvt3Vga, b);
  ASSERT_EQ(r.events.size(), 3u);
  EXPECT_EQ(r.events[1].t_us, (3 << 12) | 500);  // clamped, not looped
  EXPECT_EQ(r.events[2].t_us, (3 << 12) | 501);
  EXPECT_EQ(r.counters.time_clamped, 1u);
}

TEST(Evt3, ATimeLowSteppingBackWithNoEventBetweenKeepsTheRawTimes) {
  // As a real Gen4.1 file does: TIME_LOW runs ahead by up to 11 us, then steps back, with no
  // event in between. The events' own times are in order: none is clamped (OpenEB's decoder
  // gives the same times). An event that would lie before the one before it is clamped and
  // counted, each one.
  Bytes words;
  words.u16(time_high(7)).u16(time_low(100)).u16(addr_y(3)).u16(addr_x(1, 1));
  words.u16(time_low(111)).u16(time_low(102)).u16(addr_x(2, 1));  // no event at 111
  words.u16(time_low(103)).u16(vect_base_x(10, 0)).u16(vect_12(0x5));
  words.u16(time_low(104)).u16(addr_x(4, 0)).u16(time_low(99)).u16(addr_x(5, 0)).u16(addr_x(6, 0));
  // Long enough for the block decoders: 40 more words past the step back, in order.
  for (std::uint32_t i = 0; i < 40; ++i) words.u16(time_low(120 + i)).u16(addr_x(i, 1));
  for (const bool simd : {false, true}) {
    ReaderOptions options;
    options.simd = simd;
    const auto r = read_raw(kEvt3Vga, words, options);
    ASSERT_EQ(r.events.size(), 2u + 2u + 3u + 40u) << simd;
    const std::int64_t high = 7 << 12;
    EXPECT_EQ(r.events[0].t_us, high + 100);
    EXPECT_EQ(r.events[1].t_us, high + 102) << "not 111";
    EXPECT_EQ(r.events[2].t_us, high + 103);
    EXPECT_EQ(r.events[3].t_us, high + 103);
    EXPECT_EQ(r.events[4].t_us, high + 104);
    EXPECT_EQ(r.events[5].t_us, high + 104) << "99 would go back: clamped";
    EXPECT_EQ(r.events[6].t_us, high + 104);
    EXPECT_EQ(r.events[7].t_us, high + 120);
    EXPECT_EQ(r.counters.time_clamped, 2u) << simd;
    EXPECT_EQ(r.counters.largest_backward_step_us, 5u);
    EXPECT_TRUE(is_time_ordered(r.events));
  }
}

TEST(Evt3, AStepOfOneTimeHighBackIsClampedNotLooped) {
  Bytes b;
  b.u16(time_high(100)).u16(time_low(0)).u16(addr_y(0)).u16(addr_x(1, 1));
  b.u16(time_high(99)).u16(time_low(4095)).u16(addr_x(2, 1));
  const auto r = read_raw(kEvt3Vga, b);
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.events[1].t_us, 100 << 12);
}

TEST(Evt3, PixelsOutsideTheSensorAndReservedWordsAreCountedAndSkipped) {
  Bytes b;
  b.u16(time_high(0)).u16(time_low(1)).u16(addr_y(479)).u16(addr_x(639, 0)).u16(addr_x(640, 0));
  b.u16(addr_y(480)).u16(addr_x(3, 0)).u16(vect_base_x(0, 0)).u16(vect_12(0xFFF));
  b.u16(0x1234).u16(0xB000).u16(addr_y(1)).u16(vect_base_x(636, 1)).u16(vect_8(0xFF));
  const auto r = read_raw(kEvt3Vga, b);
  ASSERT_EQ(r.events.size(), 5u);  // (639,479) and x 636..639 of the last vector
  EXPECT_EQ(r.events[0], (Event{1, 639, 479, kOff}));
  EXPECT_EQ(r.counters.events_outside_sensor, 1u + 1u + 12u + 4u);
  EXPECT_EQ(r.counters.invalid_words, 2u);
  const std::uint64_t header_bytes = std::string(kEvt3Vga).size();
  EXPECT_EQ(r.counters.first_problem_offset, header_bytes + 4 * 2);  // x = 640
}

TEST(Evt3, TriggersCarryChannelAndEdge) {
  Bytes b;
  b.u16(time_high(2)).u16(time_low(7)).u16(static_cast<std::uint16_t>(0xA000 | 5 << 8 | 1));
  b.u16(time_low(9)).u16(static_cast<std::uint16_t>(0xA000 | 5 << 8 | 0));
  const auto r = read_raw(kEvt3Vga, b);
  ASSERT_EQ(r.triggers.size(), 2u);
  EXPECT_EQ(r.triggers[0], (Trigger{(2 << 12) | 7, 5, 1}));
  EXPECT_EQ(r.triggers[1], (Trigger{(2 << 12) | 9, 5, 0}));
}

TEST(Evt3, GeometryFromEveryHeaderForm) {
  Bytes b;
  b.u16(time_high(0)).u16(time_low(0)).u16(addr_y(700)).u16(addr_x(1200, 1));
  for (const char* header : {"% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n",
                             "% evt 3.0\n% geometry 1280x720\n% end\n",
                             "% evt 3.0\n% plugin_name hal_plugin_gen41_evk3\n",
                             "% evt 3.0\n% sensor_generation 4.1\n"}) {
    const auto r = read_raw(header, b);
    ASSERT_TRUE(r.info.geometry) << header;
    EXPECT_EQ(*r.info.geometry, (SensorGeometry{1280, 720})) << header;
    EXPECT_EQ(r.events.size(), 1u);
  }
  const auto unknown = read_raw("% evt 3.0\n", b);
  EXPECT_FALSE(unknown.info.geometry);
  EXPECT_EQ(unknown.events.size(), 1u);  // limited only by the 11-bit address
}

TEST(Evt3, TrailingPartialWordIsReported) {
  Bytes b;
  b.u16(time_high(0)).u16(time_low(0)).u16(addr_y(1)).u16(addr_x(1, 1)).u8(0x20);
  const auto r = read_raw(kEvt3Vga, b);
  EXPECT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.counters.invalid_words, 1u);
}

/// A random EVT 3.0 word stream with every word type, weighted like real streams but with the
/// rare cases (reserved words, triggers, counter loops, steps back, pixels off the sensor)
/// frequent enough to land in many 32-word blocks. `clean`: no reserved words, pixels off the
/// sensor or steps back in time, so that nearly every block goes through the SIMD decoder.
/// `sparse`: no vector words, as cameras send sparse scenes (an ADDR_X in their place).
Bytes random_evt3_words(std::uint64_t seed, std::size_t count, bool clean = false,
                        bool sparse = false) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pick(0, 999);
  std::uniform_int_distribution<std::uint32_t> any12(0, 0xFFF);
  Bytes b;
  std::uint32_t high = 5, low = 0;
  b.u16(time_high(high));
  for (std::size_t i = 0; i < count; ++i) {
    int r = pick(rng);
    if (sparse && r >= 760 && r < 920) r = 0;
    if (r < 300) {
      b.u16(addr_x(any12(rng) % (clean ? 640 : 700), any12(rng) & 1));  // sometimes beyond 640
    } else if (r < 520) {
      b.u16(addr_y(any12(rng) % (clean ? 480 : 500)));  // sometimes beyond 480
    } else if (r < 700) {
      low = std::min<std::uint32_t>(0xFFF, low + any12(rng) % 40);
      if (!clean && r < 705 && low > 20) low -= 20;  // a small step back
      b.u16(time_low(low));
    } else if (r < 760) {
      if (r < 756) {
        high += r < 740 ? 0 : 1;  // mostly repeated TIME_HIGH words, as cameras send them
      } else if (!clean) {
        high = (high + 2100) & 0xFFF;  // a jump that reads as a loop of the counter
      }
      low = 0;
      b.u16(time_high(high & 0xFFF));
    } else if (r < 800) {
      b.u16(vect_base_x(any12(rng) % (clean ? 616 : 660), any12(rng) & 1));
    } else if (r < 880) {
      b.u16(vect_12(any12(rng)));
    } else if (r < 920) {
      b.u16(vect_8(any12(rng) & 0xFF));
    } else if (r < 940) {
      b.u16(static_cast<std::uint16_t>(0xA000 | (any12(rng) & 0xF01)));  // trigger
    } else if (r < 990) {
      // CONTINUED_4, padding, IMU, OTHERS, CONTINUED_12: no state
      constexpr std::uint16_t kStateless[] = {0x7000, 0x9000, 0xD000, 0xE000, 0xF000};
      b.u16(static_cast<std::uint16_t>(kStateless[any12(rng) % 5] | any12(rng)));
    } else if (!clean) {
      constexpr std::uint16_t kReserved[] = {0x1000, 0xB000, 0xC000};
      b.u16(static_cast<std::uint16_t>(kReserved[any12(rng) % 3] | any12(rng)));
    }
  }
  return b;
}

struct Outcome {
  EventRecording recording;
  std::string error;
};

Outcome decode_evt3(const Bytes& body, bool simd, std::size_t batch) {
  ReaderOptions options;
  options.simd = simd;
  options.batch_events = batch;
  options.max_backward_step_us = 1 << 30;  // keep going through the jumps: compare everything
  Outcome outcome;
  try {
    outcome.recording = read_raw(kEvt3Vga, body, options);
  } catch (const FormatError& e) {
    outcome.error = e.what();
  }
  return outcome;
}

TEST(Evt3, SimdAndScalarDecodersAgreeOnEveryWordMix) {
  for (std::uint64_t seed = 1; seed <= 80; ++seed) {
    const Bytes body = random_evt3_words(seed, 20000 + seed * 37, seed > 40, seed % 4 == 1);
    const std::size_t batch = seed % 3 == 0 ? 500 : 65536;  // small batches end blocks early
    const Outcome scalar = decode_evt3(body, false, batch);
    const Outcome simd = decode_evt3(body, true, batch);
    ASSERT_EQ(simd.error, scalar.error) << "seed " << seed;
    const EventRecording& a = scalar.recording;
    const EventRecording& b = simd.recording;
    ASSERT_EQ(b.events.size(), a.events.size()) << "seed " << seed;
    for (std::size_t i = 0; i < a.events.size(); ++i)
      ASSERT_EQ(b.events[i], a.events[i]) << "seed " << seed << " event " << i;
    EXPECT_EQ(b.triggers, a.triggers) << "seed " << seed;
    EXPECT_EQ(b.counters.events_outside_sensor, a.counters.events_outside_sensor);
    EXPECT_EQ(b.counters.invalid_words, a.counters.invalid_words);
    EXPECT_EQ(b.counters.time_clamped, a.counters.time_clamped);
    EXPECT_EQ(b.counters.time_high_words, a.counters.time_high_words);
    EXPECT_EQ(b.counters.first_problem_offset, a.counters.first_problem_offset);
    EXPECT_GT(a.events.size(), 1000u);
    EXPECT_TRUE(is_time_ordered(a.events)) << "seed " << seed;
  }
}

TEST(Evt3, ANegativeTimeBaseHoldsWhenTheFirstTimeComesLate) {
  // More than a SIMD block of words before the first TIME_HIGH: the block with no time in it
  // once recorded time 0 as the last, and every event of a negative time base was clamped to 0.
  Bytes b;
  for (int i = 0; i < 40; ++i) b.u16(addr_y(5));  // rows, but no time yet
  b.u16(time_high(0)).u16(addr_y(7));
  for (int i = 0; i < 40; ++i) b.u16(addr_x(static_cast<std::uint32_t>(i), 1));
  b.u16(time_low(3)).u16(addr_x(1, 0));
  const std::string header =
      "% evt 3.0\n% format EVT3;height=480;width=640\n% time_base_us -54\n% end\n";
  for (const bool simd : {false, true}) {
    for (const std::size_t batch : {std::size_t{64}, std::size_t{65536}}) {
      ReaderOptions options;
      options.simd = simd;
      options.batch_events = batch;
      const auto r = read_raw(header, b, options);
      ASSERT_EQ(r.events.size(), 41u) << simd << " " << batch;
      EXPECT_EQ(r.events.front(), (Event{-54, 0, 7, kOn})) << simd << " " << batch;
      EXPECT_EQ(r.events.back(), (Event{-51, 1, 7, kOff})) << simd << " " << batch;
      EXPECT_EQ(r.counters.time_clamped, 0u) << simd << " " << batch;
    }
  }
}

TEST(Evt3, SimdAndScalarAgreeOnTheRealRecordings) {
  for (const char* name : {"ros1-eventpacket-evt3.bag", "ros2-evt3-trigger.db3"}) {
    ReaderOptions scalar_options;
    scalar_options.simd = false;
    const EventRecording scalar = read_all_events(test::real_file(name), scalar_options);
    const EventRecording simd = read_all_events(test::real_file(name));
    EXPECT_EQ(simd.events, scalar.events) << name;
    EXPECT_EQ(simd.triggers, scalar.triggers) << name;
    EXPECT_EQ(simd.counters.time_high_words, scalar.counters.time_high_words) << name;
  }
}

// EVT 2.0 words.
std::uint32_t evt2_cd(std::uint32_t p, std::uint32_t lsb, std::uint32_t x, std::uint32_t y) {
  return p << 28 | lsb << 22 | x << 11 | y;
}
std::uint32_t evt2_high(std::uint32_t v) {
  return 0x80000000u | v;
}

TEST(Evt2, DecodesEventsTriggersAndThe34BitWrap) {
  Bytes b;
  b.u32(evt2_cd(1, 0, 1, 1));  // before TIME_HIGH: dropped
  b.u32(evt2_high(0x0FFFFFFF))
      .u32(evt2_cd(1, 63, 639, 479))
      .u32(0xA0000000u | 5u << 22 | 3u << 8 | 1u);
  b.u32(evt2_high(0)).u32(evt2_cd(0, 2, 0, 0));
  b.u32(0x50000000u);  // reserved
  const auto r = read_raw("% evt 2.0\n% format EVT2;height=480;width=640\n% end\n", b);
  ASSERT_EQ(r.events.size(), 2u);
  const std::int64_t high = std::int64_t{0x0FFFFFFF} << 6;
  EXPECT_EQ(r.events[0], (Event{high | 63, 639, 479, kOn}));
  EXPECT_EQ(r.events[1], (Event{(std::int64_t{1} << 34) | 2, 0, 0, kOff}));
  ASSERT_EQ(r.triggers.size(), 1u);
  EXPECT_EQ(r.triggers[0], (Trigger{high | 63, 3, 1}));  // lsb 5 < 63: clamped to keep order
  EXPECT_EQ(r.counters.events_before_time_base, 1u);
  EXPECT_EQ(r.counters.invalid_words, 1u);
  EXPECT_EQ(r.counters.time_high_words, 2u);
}

// EVT 2.1: the logical 64-bit word, stored plain (GenX320) or legacy (IMX636) order.
std::uint64_t evt21_events(std::uint64_t p, std::uint64_t lsb, std::uint64_t x, std::uint64_t y,
                           std::uint32_t mask) {
  return p << 60 | lsb << 54 | x << 43 | y << 32 | mask;
}
std::uint64_t evt21_high(std::uint64_t v) {
  return std::uint64_t{0x8} << 60 | v << 32;
}

Bytes evt21_body(const std::vector<std::uint64_t>& words, bool legacy) {
  Bytes b;
  for (std::uint64_t w : words) b.u64(legacy ? (w << 32 | w >> 32) : w);
  return b;
}

TEST(Evt21, DecodesBothByteOrders) {
  const std::vector<std::uint64_t> words = {evt21_high(10),
                                            evt21_events(1, 3, 64, 100, 0x80000001u),
                                            evt21_events(0, 4, 1248, 719, 0xFFFFFFFFu)};
  for (const bool legacy : {false, true}) {
    for (const std::string& endianness :
         {std::string(), std::string(legacy ? ";endianness=legacy" : ";endianness=little")}) {
      const std::string header =
          "% evt 2.1\n% format EVT21" + endianness + ";height=720;width=1280\n% end\n";
      const auto r = read_raw(header, evt21_body(words, legacy));
      ASSERT_EQ(r.events.size(), 2u + 32u) << "legacy " << legacy << " header " << header;
      EXPECT_EQ(r.events[0], (Event{(10 << 6) | 3, 64, 100, kOn}));
      EXPECT_EQ(r.events[1], (Event{(10 << 6) | 3, 95, 100, kOn}));
      EXPECT_EQ(r.events[2], (Event{(10 << 6) | 4, 1248, 719, kOff}));
      EXPECT_EQ(r.events.back(), (Event{(10 << 6) | 4, 1279, 719, kOff}));
      EXPECT_EQ(r.counters.dropped(), 0u);
    }
  }
}

}  // namespace
}  // namespace evmocap::io
