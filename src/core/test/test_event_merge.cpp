#include <gtest/gtest.h>

#include <algorithm>
#include <evmocap/core/error.hpp>
#include <evmocap/core/event_merge.hpp>
#include <evmocap/core/event_slicing.hpp>
#include <random>

namespace evmocap {
namespace {

std::vector<EventBuffer> random_sources(std::mt19937_64& rng, std::size_t count) {
  std::vector<EventBuffer> sources(count);
  std::uniform_int_distribution<int> step(0, 5), length(0, 300);
  for (std::size_t s = 0; s < count; ++s) {
    std::int64_t t = step(rng);
    const int n = length(rng);
    for (int i = 0; i < n; ++i) {
      t += step(rng);
      // x carries the source, y the index within it, to check stability.
      sources[s].push_back(
          Event{t, static_cast<std::uint16_t>(s), static_cast<std::uint16_t>(i), 0});
    }
  }
  return sources;
}

/// The reference: concatenate in source order, then stable sort by time.
EventBuffer reference_merge(const std::vector<EventBuffer>& sources) {
  EventBuffer all;
  for (const EventBuffer& s : sources) all.insert(all.end(), s.begin(), s.end());
  std::stable_sort(all.begin(), all.end(),
                   [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  return all;
}

TEST(MergeTimeOrdered, EqualsStableSortOfConcatenation) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    const auto sources = random_sources(rng, 1 + static_cast<std::size_t>(trial % 6));
    std::vector<EventSpan> spans(sources.begin(), sources.end());
    EventBuffer merged;
    merge_time_ordered(spans, merged);
    ASSERT_EQ(merged, reference_merge(sources)) << "trial " << trial;
  }
}

TEST(StreamMerger, IncrementalEqualsBatchMerge) {
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 40; ++trial) {
    const auto sources = random_sources(rng, 3);
    StreamMerger merger(sources.size());
    EventBuffer out;
    std::vector<std::size_t> cursor(sources.size(), 0);
    std::uniform_int_distribution<std::size_t> chunk(1, 40);
    bool any_open = true;
    while (any_open) {
      any_open = false;
      for (std::size_t s = 0; s < sources.size(); ++s) {
        if (cursor[s] > sources[s].size()) continue;
        if (cursor[s] == sources[s].size()) {
          merger.close(s);
          cursor[s] = sources[s].size() + 1;
          continue;
        }
        const std::size_t n = std::min(chunk(rng), sources[s].size() - cursor[s]);
        merger.push(s, EventSpan(sources[s]).subspan(cursor[s], n));
        cursor[s] += n;
        any_open = true;
      }
      merger.pop_ready(out);
      ASSERT_TRUE(is_time_ordered(out));
    }
    merger.pop_ready(out);
    EXPECT_TRUE(merger.finished());
    ASSERT_EQ(out, reference_merge(sources)) << "trial " << trial;
  }
}

TEST(StreamMerger, HoldsBackUntilEverySourceHasSpoken) {
  StreamMerger merger(2);
  const EventBuffer a{{10, 0, 0, 0}, {20, 0, 0, 0}};
  merger.push(0, a);
  EventBuffer out;
  EXPECT_EQ(merger.pop_ready(out), 0u);  // source 1 could still send t < 10
  merger.push(1, EventBuffer{{15, 1, 0, 0}});
  EXPECT_EQ(merger.pop_ready(out), 1u);  // only t=10 is final; 15 may tie with a later push
  merger.close(0);
  merger.close(1);
  EXPECT_EQ(merger.pop_ready(out), 2u);
  EXPECT_EQ(out[1].t_us, 15);
  EXPECT_EQ(out[2].t_us, 20);
}

TEST(StreamMerger, RejectsBatchesGoingBackInTime) {
  StreamMerger merger(1);
  merger.push(0, EventBuffer{{10, 0, 0, 0}});
  EXPECT_THROW(merger.push(0, EventBuffer{{5, 0, 0, 0}}), ConfigError);
  EXPECT_THROW(merger.push(0, EventBuffer{{30, 0, 0, 0}, {20, 0, 0, 0}}), ConfigError);
  EXPECT_THROW(merger.push(3, EventBuffer{}), ConfigError);
  EXPECT_THROW(StreamMerger(0), ConfigError);
}

}  // namespace
}  // namespace evmocap
