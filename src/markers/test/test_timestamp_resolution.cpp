#include <gtest/gtest.h>

#include <cstdint>
#include <evmocap/markers/timestamp_resolution.hpp>
#include <random>
#include <vector>

namespace evmocap::markers {
namespace {

/// `count` distinct times from `first_us`, `tick_us` apart times a random 1 to 5, each time held
/// by 1 to 3 events; every `odd_every`-th time (0: none) is moved 1 us off its tick.
std::vector<Event> ticking(std::int64_t first_us, std::int64_t tick_us, int count,
                           int odd_every = 0) {
  std::mt19937 random(7);
  std::uniform_int_distribution<int> steps(1, 5);
  std::uniform_int_distribution<int> repeats(1, 3);
  std::vector<Event> events;
  std::int64_t t = first_us;
  for (int k = 0; k < count; ++k) {
    const std::int64_t stamped = odd_every > 0 && k % odd_every == odd_every - 1 ? t + 1 : t;
    for (int r = repeats(random); r > 0; --r) events.push_back({stamped, 3, 4, kOn});
    t += tick_us * steps(random);
  }
  return events;
}

TEST(TimestampResolution, ASensorsMicrosecondClockStaysOneMicrosecond) {
  TimestampResolution resolution;
  resolution.add(ticking(1'700'000'000'000'000, 1, 5000));
  ASSERT_TRUE(resolution.done());
  EXPECT_EQ(resolution.resolution_us(), 1.0);
}

TEST(TimestampResolution, TimesStampedPerRenderedFrameGiveTheFrameTick) {
  for (const std::int64_t tick : {10, 40, 100, 250}) {
    TimestampResolution resolution;
    resolution.add(ticking(123, tick, 400));  // the first time off the tick's multiples
    ASSERT_TRUE(resolution.done()) << tick;
    EXPECT_EQ(resolution.resolution_us(), static_cast<double>(tick)) << tick;
  }
}

TEST(TimestampResolution, AFewTimesOffTheTickAreAllowedButNotMore) {
  TimestampResolution few;
  few.add(ticking(0, 100, 400, 150));  // one in 150: 0.7 %
  EXPECT_EQ(few.resolution_us(), 100.0);
  TimestampResolution many;
  many.add(ticking(0, 100, 400, 20));  // one in 20: 5 %
  EXPECT_EQ(many.resolution_us(), 1.0);
}

TEST(TimestampResolution, UndecidedUntilEnoughDistinctTimesAreSeen) {
  TimestampResolution resolution;
  const std::vector<Event> first = ticking(0, 100, TimestampResolution::kSample / 2);
  resolution.add(first);
  EXPECT_FALSE(resolution.done());
  EXPECT_EQ(resolution.resolution_us(), 1.0);
  resolution.add(ticking(first.back().t_us + 100, 100, TimestampResolution::kSample));
  EXPECT_TRUE(resolution.done());
  EXPECT_EQ(resolution.resolution_us(), 100.0);
}

}  // namespace
}  // namespace evmocap::markers
