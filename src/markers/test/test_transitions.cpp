#include <gtest/gtest.h>

#include <evmocap/markers/transitions.hpp>
#include <random>
#include <vector>

namespace evmocap::markers {
namespace {

TEST(Transitions, PolarityChangesGiveTransitionsAndPeriods) {
  TransitionDetector detector(SensorGeometry{4, 4});
  // Pixel (1, 2): ON ON OFF OFF ON OFF ON: rises at 300 and 700, falls at 200, 500 and 900.
  const std::vector<Event> events = {
      {100, 1, 2, kOn},  {150, 1, 2, kOn},  {200, 1, 2, kOff}, {250, 1, 2, kOff}, {300, 1, 2, kOn},
      {400, 3, 0, kOff}, {500, 1, 2, kOff}, {700, 1, 2, kOn},  {900, 1, 2, kOff},
  };
  std::vector<Transition> found;
  detector.add(events, [&](const Transition& t) { found.push_back(t); });
  ASSERT_EQ(found.size(), 5u);
  EXPECT_FALSE(found[0].rising);
  EXPECT_EQ(found[0].t_us, 200);
  EXPECT_EQ(found[0].interval_us, 0);
  EXPECT_TRUE(found[1].rising);
  EXPECT_EQ(found[1].interval_us, 0);
  EXPECT_EQ(found[2].interval_us, 300);  // falls at 200 and 500
  EXPECT_EQ(found[3].interval_us, 400);  // rises at 300 and 700
  EXPECT_EQ(found[4].interval_us, 400);  // falls at 500 and 900
  for (const Transition& t : found) {
    EXPECT_EQ(t.x, 1);
    EXPECT_EQ(t.y, 2);
  }
}

TEST(Transitions, AFilterInTheLoopKeepsOnlyTheTransitionsItMarks) {
  TransitionDetector detector(SensorGeometry{4, 4});
  // The same pixel as above: transitions with intervals 0, 0, 300, 400 and 400.
  const std::vector<Event> events = {
      {100, 1, 2, kOn},  {150, 1, 2, kOn},  {200, 1, 2, kOff}, {250, 1, 2, kOff}, {300, 1, 2, kOn},
      {400, 3, 0, kOff}, {500, 1, 2, kOff}, {700, 1, 2, kOn},  {900, 1, 2, kOff},
  };
  std::vector<std::uint32_t> keep(350, 0);  // 300 kept; 400 is beyond the table
  keep[300] = 1;
  std::vector<TransitionDetector::PixelInterval> out(16);
  const auto [consumed, count] = detector.detect_kept_before(events, 800, keep, out);
  EXPECT_EQ(consumed, 8u);  // 900 is past the end
  ASSERT_EQ(count, 1u);     // the firsts of their kind (0) and 400 dropped
  EXPECT_EQ(out[0].interval_us, 300u);
  EXPECT_EQ(out[0].x, 1);
  EXPECT_EQ(out[0].y, 2);
}

TEST(Transitions, EightOrSixteenEventsAtATimeDetectAsOneAtATime) {
  // Random events on a small sensor, many pixels twice within 8 or 16 (the vector loops'
  // fallback), in runs that end inside a window and at its end. Each loop the CPU lacks is
  // the scalar one again.
  std::mt19937 random(7);
  const SensorGeometry geometry{37, 23};
  std::vector<Event> events;
  std::int64_t t_us = 1'000'000'000'000;  // beyond 32 bits
  for (int k = 0; k < 300'000; ++k) {
    // A few pixels (nearly every group has one twice); 40 pixels at a few microseconds apart
    // (half the groups do, and many intervals are kept); or the whole sensor.
    const int phase = (k / 5000) % 3;
    const std::uint32_t width = phase == 0 ? 3 : phase == 1 ? 8 : geometry.width;
    const std::uint32_t height = phase == 0 ? 2 : phase == 1 ? 5 : geometry.height;
    t_us += static_cast<std::int64_t>(random() % (phase == 1 ? 5 : 40));
    events.push_back({t_us, static_cast<std::uint16_t>(random() % width),
                      static_cast<std::uint16_t>(random() % height),
                      static_cast<std::uint8_t>(random() % 2)});
  }
  std::vector<std::uint32_t> keep(900, 0);
  for (std::size_t k = 1; k < keep.size(); ++k) keep[k] = random() % 3 == 0 ? 1u : 0u;
  std::vector<std::vector<TransitionDetector::PixelInterval>> found(3);
  for (const DetectorLoop loop :
       {DetectorLoop::kScalar, DetectorLoop::kAvx2, DetectorLoop::kFastest}) {
    const auto run = static_cast<std::size_t>(loop);
    TransitionDetector detector(geometry, loop);
    std::vector<TransitionDetector::PixelInterval> out(512);
    std::int64_t end_us = events.front().t_us + 20'000;  // windows of about 1,000 events
    for (EventSpan rest(events); !rest.empty();) {
      if (rest.front().t_us >= end_us) {
        end_us += 20'000;
        continue;
      }
      const std::size_t size = 100 + random() % 413;  // runs of any length up to 512
      const auto [consumed, count] =
          detector.detect_kept_before(rest, end_us, keep, std::span(out).first(size));
      ASSERT_GT(consumed, 0u);
      found[run].insert(found[run].end(), out.begin(),
                        out.begin() + static_cast<std::ptrdiff_t>(count));
      rest = rest.subspan(consumed);
    }
  }
  ASSERT_GT(found[0].size(), 10'000u);
  for (const std::size_t run : {1u, 2u}) {
    ASSERT_EQ(found[0].size(), found[run].size()) << run;
    for (std::size_t k = 0; k < found[0].size(); ++k) {
      ASSERT_EQ(found[0][k].x, found[run][k].x) << run << " " << k;
      ASSERT_EQ(found[0][k].y, found[run][k].y) << run << " " << k;
      ASSERT_EQ(found[0][k].interval_us, found[run][k].interval_us) << run << " " << k;
    }
  }
}

TEST(Transitions, DetectionStopsAtTheFirstEventOfTheNextWindow) {
  TransitionDetector detector(SensorGeometry{4, 4});
  const std::vector<Event> events = {
      {100, 1, 2, kOn}, {200, 1, 2, kOff}, {300, 1, 2, kOn}, {400, 1, 2, kOff}, {500, 1, 2, kOn},
  };
  std::vector<Transition> out(8);
  const auto [consumed, count] = detector.detect_before(events, 400, out);
  EXPECT_EQ(consumed, 3u);  // 400 belongs to the next window
  EXPECT_EQ(count, 2u);     // the first event is no transition
  const auto [rest_consumed, rest_count] =
      detector.detect_before(std::span(events).subspan(consumed), 1000, out);
  EXPECT_EQ(rest_consumed, 2u);
  EXPECT_EQ(rest_count, 2u);
  EXPECT_EQ(out[0].interval_us, 200);  // falls at 200 and 400: the state carried over
  // No more events are read than the output has room for, transitions or not.
  TransitionDetector again(SensorGeometry{4, 4});
  std::vector<Transition> two(2);
  const auto [two_consumed, two_count] = again.detect_before(events, 1000, two);
  EXPECT_EQ(two_consumed, 2u);
  EXPECT_EQ(two_count, 1u);
  EXPECT_EQ(two[0].t_us, 200);
}

TEST(Transitions, HistogramBinsFrequencies) {
  FrequencyHistogram histogram(10.0, 2000.0);
  histogram.add({0, 0, 0, true, 1000});  // 1000 Hz
  histogram.add({0, 0, 0, true, 1000});
  histogram.add({0, 0, 0, true, 0});    // no period yet: ignored
  histogram.add({0, 0, 0, true, 100});  // 10 kHz: beyond the range
  EXPECT_EQ(histogram.counts()[100], 2u);
  std::uint64_t total = 0;
  for (const auto c : histogram.counts()) total += c;
  EXPECT_EQ(total, 2u);
}

}  // namespace
}  // namespace evmocap::markers
