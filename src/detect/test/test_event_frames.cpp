#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/event_frames.hpp>
#include <random>
#include <vector>

namespace evmocap::detect {
namespace {

/// Events at random pixels and polarities, times increasing by 0-`max_step_us`.
std::vector<Event> random_events(std::size_t count, SensorGeometry sensor, std::int64_t start_us,
                                 std::int64_t max_step_us, std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::uniform_int_distribution<int> x(0, sensor.width - 1);
  std::uniform_int_distribution<int> y(0, sensor.height - 1);
  std::uniform_int_distribution<std::int64_t> step(0, max_step_us);
  std::vector<Event> events;
  std::int64_t t = start_us;
  for (std::size_t i = 0; i < count; ++i) {
    t += step(random);
    events.push_back({t, static_cast<std::uint16_t>(x(random)),
                      static_cast<std::uint16_t>(y(random)),
                      static_cast<std::uint8_t>(random() % 2 == 0 ? kOn : kOff)});
  }
  return events;
}

struct Frame {
  std::int64_t t_begin_us;
  std::int64_t t_end_us;
  std::size_t events;
  std::vector<float> values;
};

std::vector<Frame> frames_of(const EventFrameConfig& config, const std::vector<Event>& events,
                             std::size_t batch = 1000) {
  EventFrameBuilder builder(config);
  std::vector<Frame> frames;
  const auto keep = [&](const EventFrame& f) {
    EXPECT_EQ(f.values.size(), static_cast<std::size_t>(f.channels) *
                                   static_cast<std::size_t>(f.width) *
                                   static_cast<std::size_t>(f.height));
    frames.push_back({f.t_begin_us, f.t_end_us, f.events, {f.values.begin(), f.values.end()}});
  };
  for (std::size_t i = 0; i < events.size(); i += batch)
    builder.push(std::span(events).subspan(i, std::min(batch, events.size() - i)), keep);
  builder.flush(keep);
  return frames;
}

/// Counts over [begin, end) by brute force: channel 2 * bin + (OFF ? 1 : 0).
std::vector<float> counted(const std::vector<Event>& events, std::int64_t begin_us,
                           std::int64_t end_us, int bins, int downscale, SensorGeometry sensor) {
  const int width = (sensor.width + downscale - 1) / downscale;
  const int height = (sensor.height + downscale - 1) / downscale;
  const std::size_t plane = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  std::vector<float> values(2 * static_cast<std::size_t>(bins) * plane, 0.0f);
  const std::int64_t bin_us = (end_us - begin_us) / bins;
  for (const Event& e : events) {
    if (e.t_us < begin_us || e.t_us >= end_us) continue;
    const auto bin = static_cast<std::size_t>((e.t_us - begin_us) / bin_us);
    const std::size_t channel = 2 * bin + (e.polarity == kOn ? 0 : 1);
    values[channel * plane + static_cast<std::size_t>(e.y / downscale * width + e.x / downscale)] +=
        1.0f;
  }
  return values;
}

std::size_t events_in(const std::vector<Event>& events, std::int64_t begin_us,
                      std::int64_t end_us) {
  return static_cast<std::size_t>(std::count_if(events.begin(), events.end(), [&](const Event& e) {
    return e.t_us >= begin_us && e.t_us < end_us;
  }));
}

constexpr SensorGeometry kVga{640, 480};

TEST(EventFrames, HistogramsCountEveryEventOnceInItsWindow) {
  const auto events = random_events(200000, kVga, 1'000'123, 2, 1);
  EventFrameConfig config;
  config.sensor = kVga;
  const auto frames = frames_of(config, events);
  std::size_t total = 0;
  ASSERT_GT(frames.size(), 5u);
  for (const Frame& f : frames) {
    EXPECT_EQ(f.t_end_us - f.t_begin_us, 20000);
    EXPECT_EQ(f.t_end_us % 20000, 0);
    EXPECT_EQ(f.events, events_in(events, f.t_begin_us, f.t_end_us));
    EXPECT_EQ(f.values, counted(events, f.t_begin_us, f.t_end_us, 1, 1, kVga)) << f.t_end_us;
    total += f.events;
  }
  EXPECT_EQ(total, events.size());
}

TEST(EventFrames, SlidingWindowsOverlapByTheirStride) {
  const auto events = random_events(50000, kVga, 0, 3, 2);
  EventFrameConfig config;
  config.sensor = kVga;
  config.window_us = 20000;
  config.stride_us = 5000;
  const auto frames = frames_of(config, events, 777);
  ASSERT_GT(frames.size(), 15u);  // 75 ms of events
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Frame& f = frames[i];
    if (i > 0) {
      EXPECT_EQ(f.t_end_us - frames[i - 1].t_end_us, 5000);
    }
    EXPECT_EQ(f.values, counted(events, f.t_begin_us, f.t_end_us, 1, 1, kVga)) << f.t_end_us;
  }
  // The first window to hold the first event, and the last to hold the last.
  EXPECT_LE(frames.front().t_end_us - 5000, events.front().t_us);
  EXPECT_GT(frames.front().t_end_us, events.front().t_us);
  EXPECT_LE(frames.back().t_begin_us, events.back().t_us);
  EXPECT_GT(frames.back().t_begin_us + 5000, events.back().t_us);
}

TEST(EventFrames, DownscaledBlocksSumTheirPixelsAndTheEdgeKeepsItsPart) {
  const SensorGeometry davis{346, 260};
  const auto events = random_events(40000, davis, 5, 2, 3);
  EventFrameConfig config;
  config.sensor = davis;
  config.downscale = 4;
  EventFrameBuilder builder(config);
  EXPECT_EQ(builder.width(), 87);
  EXPECT_EQ(builder.height(), 65);
  for (const Frame& f : frames_of(config, events))
    EXPECT_EQ(f.values, counted(events, f.t_begin_us, f.t_end_us, 1, 4, davis));
}

TEST(EventFrames, TimeBinsStackTheWindowsPartsOldestFirst) {
  // Sliding windows (summed from a ring of parts) and back-to-back ones (counted in place),
  // across a gap of a few windows.
  std::vector<Event> events = random_events(60000, kVga, 333, 2, 4);
  for (Event e : random_events(20000, kVga, events.back().t_us + 75000, 2, 9)) events.push_back(e);
  for (const std::int64_t stride_us : {10000, 20000}) {
    EventFrameConfig config;
    config.kind = FrameKind::kTimeBins;
    config.sensor = kVga;
    config.window_us = 20000;
    config.time_bins = 4;
    config.stride_us = stride_us;
    EventFrameBuilder builder(config);
    EXPECT_EQ(builder.channels(), 8);
    const auto frames = frames_of(config, events);
    ASSERT_GT(frames.size(), 5u);
    std::size_t total = 0;
    for (const Frame& f : frames) {
      EXPECT_EQ(f.values, counted(events, f.t_begin_us, f.t_end_us, 4, 1, kVga))
          << f.t_end_us << " stride " << stride_us;
      total += f.events;
    }
    EXPECT_EQ(total, events.size() * static_cast<std::size_t>(20000 / stride_us));
  }
}

TEST(EventFrames, TimeSurfacesDecayFromEachPixelsNewestEvent) {
  const SensorGeometry small{32, 24};
  const auto events = random_events(5000, small, 0, 20, 5);
  EventFrameConfig config;
  config.kind = FrameKind::kTimeSurface;
  config.sensor = small;
  config.time_surface_tau_us = 3000.0;
  const auto frames = frames_of(config, events);
  ASSERT_GT(frames.size(), 2u);
  for (const Frame& f : frames) {
    std::vector<float> expected(2 * 32 * 24, 0.0f);
    std::vector<std::int64_t> newest(expected.size(), -1);
    for (const Event& e : events)
      if (e.t_us < f.t_end_us)
        newest[(e.polarity == kOn ? 0u : 1u) * 32u * 24u + e.y * 32u + e.x] = e.t_us;
    for (std::size_t i = 0; i < newest.size(); ++i)
      if (newest[i] >= 0)
        expected[i] =
            static_cast<float>(std::exp(-static_cast<double>(f.t_end_us - newest[i]) / 3000.0));
    ASSERT_EQ(f.values.size(), expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i)
      EXPECT_NEAR(f.values[i], expected[i], 1e-6) << i << " at " << f.t_end_us;
  }
}

TEST(EventFrames, AGapMakesNoFramesAndATimeJumpCannotMakeItLoop) {
  std::vector<Event> events = random_events(1000, kVga, 0, 10, 6);
  const std::int64_t last_before_gap = events.back().t_us;
  for (Event e : random_events(1000, kVga, 4'000'000'000'000, 10, 7)) events.push_back(e);
  EventFrameConfig config;
  config.sensor = kVga;
  config.window_us = 20000;
  config.stride_us = 1000;
  const auto frames = frames_of(config, events);
  std::size_t total = 0;
  for (const Frame& f : frames) {
    EXPECT_GT(f.events, 0u);
    EXPECT_TRUE(f.t_end_us <= last_before_gap + 21000 || f.t_begin_us >= 3'999'999'980'000);
    total += f.events;
  }
  EXPECT_LT(frames.size(), 200u);
  EXPECT_GT(total, 0u);
}

TEST(EventFrames, EventsOffTheSensorAreCountedAndLeftOut) {
  std::vector<Event> events = random_events(1000, kVga, 0, 10, 8);
  events[10].x = 640;
  events[20].y = 5000;
  EventFrameConfig config;
  config.sensor = kVga;
  EventFrameBuilder builder(config);
  std::size_t framed = 0;
  const auto count = [&](const EventFrame& f) { framed += f.events; };
  builder.push(events, count);
  builder.flush(count);
  EXPECT_EQ(builder.off_sensor_events(), 2u);
  EXPECT_EQ(framed, 998u);
}

TEST(EventFrames, RefusesSettingsThatCannotMakeFrames) {
  const auto refused = [](auto change) {
    EventFrameConfig config;
    config.sensor = kVga;
    change(config);
    EXPECT_THROW(EventFrameBuilder{config}, ConfigError);
  };
  refused([](EventFrameConfig& c) { c.sensor = {}; });
  refused([](EventFrameConfig& c) { c.window_us = 0; });
  refused([](EventFrameConfig& c) { c.stride_us = -1; });
  refused([](EventFrameConfig& c) { c.stride_us = 30000; });  // longer than the window
  refused([](EventFrameConfig& c) { c.stride_us = 3000; });   // 20 ms is not whole strides
  refused([](EventFrameConfig& c) { c.downscale = 0; });
  refused([](EventFrameConfig& c) {
    c.kind = FrameKind::kTimeBins;
    c.time_bins = 3;  // 20 ms is not three whole microsecond bins
  });
  refused([](EventFrameConfig& c) {
    c.kind = FrameKind::kTimeSurface;
    c.time_surface_tau_us = 0.0;
  });
  EXPECT_EQ(frame_kind_from_string("time-bins"), FrameKind::kTimeBins);
  EXPECT_THROW((void)frame_kind_from_string("voxels"), ConfigError);
}

}  // namespace
}  // namespace evmocap::detect
