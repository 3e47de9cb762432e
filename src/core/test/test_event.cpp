#include <gtest/gtest.h>

#include <cstring>
#include <evmocap/core/event.hpp>

namespace evmocap {
namespace {

TEST(Event, IsSixteenBytesTimeFirst) {
  const Event e{123456789, 17, 42, kOn};
  unsigned char bytes[sizeof(Event)];
  std::memcpy(bytes, &e, sizeof e);
  std::int64_t t = 0;
  std::memcpy(&t, bytes, sizeof t);
  EXPECT_EQ(t, 123456789);
  EXPECT_EQ(sizeof(Event), 16u);
}

TEST(Event, EqualityComparesEveryField) {
  const Event a{1, 2, 3, kOn};
  EXPECT_EQ(a, (Event{1, 2, 3, kOn}));
  EXPECT_NE(a, (Event{1, 2, 3, kOff}));
  EXPECT_NE(a, (Event{1, 2, 4, kOn}));
  EXPECT_NE(a, (Event{1, 5, 3, kOn}));
  EXPECT_NE(a, (Event{0, 2, 3, kOn}));
}

TEST(SensorGeometry, ContainsIsHalfOpen) {
  const SensorGeometry g{640, 480};
  EXPECT_TRUE(g.contains(0, 0));
  EXPECT_TRUE(g.contains(639, 479));
  EXPECT_FALSE(g.contains(640, 0));
  EXPECT_FALSE(g.contains(0, 480));
}

}  // namespace
}  // namespace evmocap
