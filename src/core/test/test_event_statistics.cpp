#include <gtest/gtest.h>

#include <evmocap/core/event_statistics.hpp>
#include <random>

namespace evmocap {
namespace {

TEST(EventStatistics, MatchesBruteForceOverBatches) {
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> coord(0, 639), pol(0, 1);
  std::uniform_int_distribution<std::int64_t> t(-1000, 1000000);
  EventBuffer all;
  EventStatistics stats;
  for (int b = 0; b < 10; ++b) {
    EventBuffer batch;
    for (int i = 0; i < 1000; ++i) {
      batch.push_back(Event{t(rng), static_cast<std::uint16_t>(coord(rng)),
                            static_cast<std::uint16_t>(coord(rng) % 480),
                            static_cast<std::uint8_t>(pol(rng))});
    }
    stats.add(batch);
    all.insert(all.end(), batch.begin(), batch.end());
  }
  std::uint64_t on = 0;
  std::int64_t tmin = all[0].t_us, tmax = all[0].t_us;
  int xmin = 9999, xmax = 0, ymin = 9999, ymax = 0;
  for (const Event& e : all) {
    on += e.polarity;
    tmin = std::min(tmin, e.t_us);
    tmax = std::max(tmax, e.t_us);
    xmin = std::min<int>(xmin, e.x);
    xmax = std::max<int>(xmax, e.x);
    ymin = std::min<int>(ymin, e.y);
    ymax = std::max<int>(ymax, e.y);
  }
  EXPECT_EQ(stats.count(), all.size());
  EXPECT_EQ(stats.on(), on);
  EXPECT_EQ(stats.off(), all.size() - on);
  EXPECT_EQ(stats.t_first_us(), tmin);
  EXPECT_EQ(stats.t_last_us(), tmax);
  EXPECT_EQ(stats.x_min(), xmin);
  EXPECT_EQ(stats.x_max(), xmax);
  EXPECT_EQ(stats.y_min(), ymin);
  EXPECT_EQ(stats.y_max(), ymax);
  EXPECT_NEAR(stats.rate_hz(),
              static_cast<double>(all.size()) * 1e6 / static_cast<double>(tmax - tmin), 1e-6);
}

TEST(EventStatistics, EmptyHasNoRate) {
  EventStatistics stats;
  EXPECT_EQ(stats.count(), 0u);
  EXPECT_EQ(stats.rate_hz(), 0.0);
}

}  // namespace
}  // namespace evmocap
