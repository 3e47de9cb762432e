#include <gtest/gtest.h>

#include <evmocap/core/time.hpp>

namespace evmocap {
namespace {

TEST(Time, FromSecondsRoundsToNearestMicrosecond) {
  EXPECT_EQ(from_seconds(1.0000004).count(), 1000000);
  EXPECT_EQ(from_seconds(1.0000006).count(), 1000001);
  EXPECT_EQ(from_seconds(-0.0000016).count(), -2);
  EXPECT_DOUBLE_EQ(to_seconds(Duration{2500000}), 2.5);
}

TEST(Time, TimestampArithmetic) {
  Timestamp t{1000};
  t += Duration{500};
  EXPECT_EQ(t.us(), 1500);
  EXPECT_EQ((t - Timestamp{1000}).count(), 500);
  EXPECT_LT(Timestamp{1}, Timestamp{2});
  EXPECT_DOUBLE_EQ(Timestamp{2500000}.seconds(), 2.5);
}

}  // namespace
}  // namespace evmocap
