#include <gtest/gtest.h>

#include <evmocap/core/event_slicing.hpp>
#include <limits>
#include <random>

namespace evmocap {
namespace {

EventBuffer random_ordered_events(std::mt19937_64& rng, std::size_t n) {
  EventBuffer events;
  std::int64_t t = 0;
  std::uniform_int_distribution<int> step(0, 3);
  for (std::size_t i = 0; i < n; ++i) {
    t += step(rng);
    events.push_back(Event{t, static_cast<std::uint16_t>(i % 128), 0, kOn});
  }
  return events;
}

TEST(SliceTime, IsHalfOpen) {
  const EventBuffer events{{10, 0, 0, kOn}, {20, 0, 0, kOn}, {20, 1, 0, kOn}, {30, 0, 0, kOn}};
  const EventSpan s = slice_time(events, 20, 30);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].x, 0);
  EXPECT_EQ(s[1].x, 1);
  EXPECT_EQ(slice_time(events, 0, 10).size(), 0u);
  EXPECT_EQ(slice_time(events, 0, 11).size(), 1u);
  EXPECT_EQ(slice_time(events, 30, 30).size(), 0u);
  EXPECT_EQ(slice_time(events, 31, 10).size(), 0u);
  EXPECT_EQ(slice_time(events, -100, 1000).size(), 4u);
}

TEST(SliceTime, MatchesBruteForceOnRandomStreams) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const EventBuffer events = random_ordered_events(rng, 500);
    std::uniform_int_distribution<std::int64_t> tdist(-5, events.back().t_us + 5);
    for (int q = 0; q < 20; ++q) {
      const std::int64_t t0 = tdist(rng), t1 = tdist(rng);
      std::size_t expected = 0;
      for (const Event& e : events) expected += (e.t_us >= t0 && e.t_us < t1);
      const EventSpan s = slice_time(events, t0, t1);
      ASSERT_EQ(s.size(), expected);
      for (const Event& e : s) {
        ASSERT_GE(e.t_us, t0);
        ASSERT_LT(e.t_us, t1);
      }
    }
  }
}

TEST(NextDelivery, EndsAtTheEventCountOrTheTimeSpanWhicheverComesFirst) {
  const EventBuffer events{{100, 0, 0, kOn},  {100, 1, 0, kOn},  {600, 2, 0, kOn},
                           {1099, 3, 0, kOn}, {1100, 4, 0, kOn}, {5000, 5, 0, kOn}};
  EXPECT_EQ(next_delivery(events, 4096, 1000).size(), 4u);  // 1100 is 1 ms after the first
  EXPECT_EQ(next_delivery(events, 3, 1000).size(), 3u);
  EXPECT_EQ(next_delivery(EventSpan(events).subspan(4), 4096, 1000).size(), 1u);
  EXPECT_EQ(next_delivery(events, 0, 0).size(), 1u);  // always progress
  EXPECT_EQ(next_delivery(EventSpan{}, 4096, 1000).size(), 0u);
  const EventBuffer late{{std::numeric_limits<std::int64_t>::max() - 1, 0, 0, kOn},
                         {std::numeric_limits<std::int64_t>::max(), 1, 0, kOn}};
  EXPECT_EQ(next_delivery(late, 4096, 1000).size(), 1u);
}

TEST(NextDelivery, CoversAStreamInOrderWithoutLosingAnEvent) {
  std::mt19937_64 rng(11);
  const EventBuffer events = random_ordered_events(rng, 20000);
  std::size_t covered = 0;
  std::size_t deliveries = 0;
  for (EventSpan rest(events); !rest.empty(); ++deliveries) {
    const EventSpan delivery = next_delivery(rest, 500, 300);
    ASSERT_FALSE(delivery.empty());
    ASSERT_LE(delivery.size(), 500u);
    ASSERT_LT(delivery.back().t_us - delivery.front().t_us, 300);
    if (delivery.size() < rest.size() && delivery.size() < 500u) {
      ASSERT_GE(rest[delivery.size()].t_us - delivery.front().t_us, 300);
    }
    covered += delivery.size();
    rest = rest.subspan(delivery.size());
  }
  EXPECT_EQ(covered, events.size());
  EXPECT_GT(deliveries, events.size() / 500);  // the span ended some before the count
}

TEST(IsTimeOrdered, DetectsDisorder) {
  EXPECT_TRUE(is_time_ordered(EventBuffer{{1, 0, 0, 0}, {1, 0, 0, 0}, {2, 0, 0, 0}}));
  EXPECT_FALSE(is_time_ordered(EventBuffer{{2, 0, 0, 0}, {1, 0, 0, 0}}));
}

}  // namespace
}  // namespace evmocap
