#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/markers/marker_tracker.hpp>
#include <random>
#include <vector>

namespace evmocap::markers {
namespace {

/// A square of `side` pixels from (x, y), without its corners when it is wider than 3 (a round
/// spot), blinking at `frequency_hz` from `from_us` to `until_us`, its edges 250 us after the
/// multiples of its period (away from the windows' ends, which start at 0).
void blink_square(std::vector<Event>& events, int x, int y, int side, double frequency_hz,
                  std::int64_t from_us, std::int64_t until_us) {
  const double period_us = 1e6 / frequency_hz;
  for (int n = 0;; ++n) {
    const auto rise = static_cast<std::int64_t>(250.0 + n * period_us);
    if (rise >= until_us) break;
    if (rise < from_us) continue;
    const auto fall = static_cast<std::int64_t>(250.0 + (n + 0.5) * period_us);
    for (int dy = 0; dy < side; ++dy)
      for (int dx = 0; dx < side; ++dx) {
        const bool corner = (dx == 0 || dx == side - 1) && (dy == 0 || dy == side - 1);
        if (side > 3 && corner) continue;
        const auto px = static_cast<std::uint16_t>(x + dx);
        const auto py = static_cast<std::uint16_t>(y + dy);
        events.push_back({rise, px, py, kOn});
        events.push_back({fall, px, py, kOff});
      }
  }
}

/// Observations of LED 0 at a lone pixel (a hot pixel) that blinks at its frequency elsewhere,
/// while the LED is out of view for a few windows (30 to 36 ms).
int observations_of_the_lone_pixel(const TrackerConfig& tracker) {
  MarkerModel model;
  model.bodies.push_back({"rig",
                          {{0, 1000.0, {0.1, 0.0, 0.0}},
                           {1, 1300.0, {0.0, 0.1, 0.0}},
                           {2, 1600.0, {-0.1, 0.0, 0.0}}}});
  std::vector<Event> events{{0, 0, 0, kOn}};
  blink_square(events, 25, 30, 5, 1000.0, 0, 30000);      // LED 0, until it leaves the view
  blink_square(events, 25, 30, 5, 1000.0, 36000, 50000);  // and back
  blink_square(events, 10, 10, 3, 1300.0, 0, 50000);
  blink_square(events, 40, 10, 3, 1600.0, 0, 50000);
  blink_square(events, 55, 40, 1, 1e6 / 1020.0, 0, 50000);  // the lone pixel, 20 us off
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  MarkerTracker::Config config;
  config.tracker = tracker;
  MarkerTracker markers(SensorGeometry{64, 48}, model, config);
  int at_the_lone_pixel = 0;
  int at_the_led = 0;
  markers.add(events, [&](std::span<const MarkerObservation> observations) {
    for (const MarkerObservation& o : observations) {
      if (o.marker != 0) continue;
      if (std::hypot(o.u_px - 55.0, o.v_px - 40.0) < 1.0) {
        at_the_lone_pixel += o.t_us > 10000 ? 1 : 0;  // before, the LED is new too
      } else if (o.t_us > 5000 && (o.t_us <= 29000 || o.t_us > 40000)) {
        EXPECT_NEAR(o.u_px, 27.0, 0.5);
        EXPECT_NEAR(o.v_px, 32.0, 0.5);
        ++at_the_led;
      }
    }
  });
  EXPECT_GE(at_the_led, 25);
  return at_the_lone_pixel;
}

TEST(MarkerTracker, AnLedOutOfViewIsNotTakenForAWeakNoisePixel) {
  // The LED's particles weigh 44, the lone pixel's 3.2 (1.6 per window, above min_weight): it
  // is not the LED's weaker self.
  EXPECT_EQ(observations_of_the_lone_pixel(TrackerConfig{}), 0);
  TrackerConfig without;
  without.min_weight_share = 0.0;
  EXPECT_GE(observations_of_the_lone_pixel(without), 2);  // in the windows without the LED
}

TEST(MarkerTracker, ASlowLedMissingFromAWindowIsHeldNotTakenForClutterBornThere) {
  // A one-pixel LED at 450 Hz changes every 1.11 ms, so about one window in nine has none of
  // its transitions. In such a window a clutter pixel elsewhere has one interval of exactly
  // the LED's period: the map's only candidate. The LED's particle is held; the clutter's,
  // born in that window, is not reported for it.
  MarkerModel model;
  model.bodies.push_back(
      {"rig",
       {{0, 450.0, {0.1, 0.0, 0.0}}, {1, 1300.0, {0.0, 0.1, 0.0}}, {2, 1600.0, {-0.1, 0.0, 0.0}}}});
  std::vector<Event> events{{0, 0, 0, kOn}};
  blink_square(events, 20, 30, 1, 450.0, 0, 60000);
  blink_square(events, 10, 10, 3, 1300.0, 0, 60000);
  blink_square(events, 40, 10, 3, 1600.0, 0, 60000);
  const double period_us = 1e6 / 450.0;
  const auto led_changes_in = [&](std::int64_t window) {
    for (int n = 0; n < 60; ++n) {
      const auto t = static_cast<std::int64_t>(250.0 + n * period_us / 2.0);
      if (t >= 1000 * window && t < 1000 * (window + 1)) return true;
    }
    return false;
  };
  std::vector<std::int64_t> clutter_windows;
  for (std::int64_t window = 10; window < 58; ++window)
    if (!led_changes_in(window)) clutter_windows.push_back(window);
  ASSERT_GE(clutter_windows.size(), 4u);
  for (const std::int64_t window : clutter_windows) {
    const std::int64_t rise = 1000 * window + 500;
    const auto earlier = rise - static_cast<std::int64_t>(std::lround(period_us));
    events.push_back({earlier, 50, 40, kOn});
    events.push_back({earlier + 10, 50, 40, kOff});
    events.push_back({rise, 50, 40, kOn});
    events.push_back({rise + 10, 50, 40, kOff});
  }
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  MarkerTracker markers(SensorGeometry{64, 48}, model, MarkerTracker::Config{});
  int at_the_clutter = 0;
  int held = 0;
  markers.add(events, [&](std::span<const MarkerObservation> observations) {
    std::int64_t newest_us = 0;
    for (const MarkerObservation& o : observations) newest_us = std::max(newest_us, o.t_us);
    for (const MarkerObservation& o : observations) {
      if (o.marker != 0) continue;
      if (std::hypot(o.u_px - 50.0, o.v_px - 40.0) < 1.0) ++at_the_clutter;
      if (std::hypot(o.u_px - 20.0, o.v_px - 30.0) < 0.5 && o.t_us < newest_us) ++held;
    }
  });
  EXPECT_EQ(at_the_clutter, 0);
  EXPECT_GE(held, 1);
}

/// Observations of each LED of four in 300 ms of events whose times are rounded down to 100 us,
/// as a generator rendering 10,000 frames a second stamps them. The 1610 Hz LED lights one
/// pixel (a far LED), the others 3x3.
std::vector<int> observations_with_times_of_a_100_us_tick(bool detect, double& resolution_us) {
  MarkerModel model;
  const std::vector<double> frequencies{740.0, 1030.0, 1320.0, 1610.0};
  model.bodies.push_back({"rig", {}});
  for (int k = 0; k < 4; ++k)
    model.bodies[0].leds.push_back(
        {k, frequencies[static_cast<std::size_t>(k)], {0.1 * (k % 2), 0.1 * (k / 2), 0.0}});
  std::vector<Event> events;
  for (int k = 0; k < 4; ++k)
    blink_square(events, 10 + 15 * k, 20, k == 3 ? 1 : 3, frequencies[static_cast<std::size_t>(k)],
                 0, 300000);
  for (Event& e : events) e.t_us = e.t_us / 100 * 100;
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  MarkerTracker::Config config;
  config.detect_timestamp_resolution = detect;
  config.maps.min_period_sigma_us = 0.0;  // the thesis' tolerance alone, to see the tick's
  MarkerTracker markers(SensorGeometry{80, 40}, model, config);
  std::vector<int> per_led(4, 0);
  for (std::size_t begin = 0; begin < events.size(); begin += 500) {  // a stream, in pieces
    const EventSpan piece =
        EventSpan(events).subspan(begin, std::min<std::size_t>(500, events.size() - begin));
    markers.add(piece, [&](std::span<const MarkerObservation> observations) {
      for (const MarkerObservation& o : observations)
        if (std::hypot(o.u_px - (o.marker == 3 ? 55.0 : 11.0 + 15.0 * o.marker),
                       o.v_px - (o.marker == 3 ? 20.0 : 21.0)) < 0.5)
          ++per_led[static_cast<std::size_t>(o.marker)];
    });
  }
  resolution_us = markers.timestamp_resolution_us();
  return per_led;
}

TEST(MarkerTracker, TimesOfAFrameTickAreDetectedAndAllowedFor) {
  double resolution_us = 0.0;
  const std::vector<int> plain = observations_with_times_of_a_100_us_tick(false, resolution_us);
  EXPECT_EQ(resolution_us, 1.0);
  const std::vector<int> detected = observations_with_times_of_a_100_us_tick(true, resolution_us);
  EXPECT_EQ(resolution_us, 100.0);
  // At the default tolerance the rounded intervals miss the faster LEDs' periods (1320 Hz: 700
  // and 800 us against 758 +- 17 us; 1610 Hz: 600 and 700 against 621 +- 12): too few LEDs
  // for the body. Allowing for the tick, every LED is seen in most of the 300 windows, the
  // one-pixel 1610 Hz LED too.
  EXPECT_EQ(plain[2] + plain[3], 0);
  for (int k = 0; k < 4; ++k) EXPECT_GT(detected[static_cast<std::size_t>(k)], 200) << k;
}

/// A uniform disc of `radius_px` about (x, y) blinking at `frequency_hz` for `duration_us`,
/// each pixel firing each edge once, after an exponential latency of mean `latency_us`.
void latent_disc(std::vector<Event>& events, double x, double y, double radius_px,
                 double frequency_hz, double latency_us, double duration_us, std::mt19937& random) {
  std::exponential_distribution<double> latency(1.0 / latency_us);
  const double period_us = 1e6 / frequency_hz;
  for (int py = static_cast<int>(y - radius_px); py <= static_cast<int>(y + radius_px) + 1; ++py)
    for (int px = static_cast<int>(x - radius_px); px <= static_cast<int>(x + radius_px) + 1;
         ++px) {
      if (std::hypot(px - x, py - y) > radius_px) continue;
      for (int n = 0; n * period_us < duration_us; ++n)
        for (const auto& [at_us, polarity] :
             {std::pair{n * period_us, kOn}, std::pair{(n + 0.5) * period_us, kOff}})
          events.push_back({static_cast<std::int64_t>(100.0 + at_us + latency(random)),
                            static_cast<std::uint16_t>(px), static_cast<std::uint16_t>(py),
                            polarity});
    }
}

/// The spread and floor a tracker of `config` measures on `events` (sorted here) over an 80x64
/// sensor, and marker 3's mean distance from (x, y) over its observations after 200 ms.
struct LateRun {
  double spread_us;
  double floor_us;
  double late_offset_px;
};
LateRun track_late_offset(std::vector<Event>& events, const MarkerModel& model,
                          const MarkerTracker::Config& config, double x, double y) {
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  MarkerTracker tracker(SensorGeometry{80, 64}, model, config);
  double offset_px = 0.0;
  int late = 0;
  tracker.add(events, [&](std::span<const MarkerObservation> observations) {
    for (const MarkerObservation& o : observations) {
      if (o.marker != 3 || o.t_us < 200000) continue;
      offset_px += std::hypot(o.u_px - x, o.v_px - y);
      ++late;
    }
  });
  EXPECT_GT(late, 80);
  return {tracker.interval_spread_us(), tracker.period_floor_us(),
          late > 0 ? offset_px / late : 100.0};
}

/// Four LEDs, the 2820 Hz one a disc of 3.5 px, each edge after `latency_us` on average.
LateRun track_latent_discs(double latency_us, double max_period_sigma_us) {
  const std::vector<double> frequencies_hz{1150.0, 1475.0, 1890.0, 2820.0};
  const std::vector<std::pair<double, double>> centres{
      {20.0, 20.0}, {60.0, 20.0}, {20.0, 50.0}, {60.3, 50.4}};
  std::mt19937 random(5);
  std::vector<Event> events;
  MarkerModel model;
  model.bodies.push_back({"rig", {}});
  for (std::size_t k = 0; k < frequencies_hz.size(); ++k) {
    latent_disc(events, centres[k].first, centres[k].second, k == 3 ? 3.5 : 1.5, frequencies_hz[k],
                latency_us, 300000.0, random);
    model.bodies[0].leds.push_back(
        {static_cast<int>(k), frequencies_hz[k], {0.1 * static_cast<double>(k), 0.0, 0.0}});
  }
  // The disc's centre as its pixels have it.
  double sum_x = 0.0, sum_y = 0.0;
  int pixels = 0;
  for (int py = 40; py < 60; ++py)
    for (int px = 50; px < 70; ++px)
      if (std::hypot(px - 60.3, py - 50.4) <= 3.5) {
        sum_x += px;
        sum_y += py;
        ++pixels;
      }
  MarkerTracker::Config config;
  config.maps.max_period_sigma_us = max_period_sigma_us;
  config.maps.measure_interval_spread = max_period_sigma_us > config.maps.min_period_sigma_us;
  return track_late_offset(events, model, config, sum_x / pixels, sum_y / pixels);
}

TEST(MarkerTracker, TheStreamsOwnLatencySpreadWidensThePeriodTolerance) {
  // Two exponential latencies of mean 40 us apart: a Laplace distribution of standard deviation
  // 40 sqrt(2) = 56.6 us, where the floor allows 20: the large disc's pixels weigh at random,
  // and its blob stops inside it.
  const LateRun fixed = track_latent_discs(40.0, 20.0);
  EXPECT_EQ(fixed.spread_us, 0.0);
  EXPECT_EQ(fixed.floor_us, 20.0);
  const LateRun measured = track_latent_discs(40.0, 80.0);
  EXPECT_NEAR(measured.spread_us, 56.6, 8.0);
  EXPECT_NEAR(measured.floor_us, measured.spread_us, 0.1 * measured.spread_us);
  EXPECT_GT(fixed.late_offset_px, 0.4);
  // Widened, and its ring lit against the 3x3 around the strongest pixel (0.30 px against the
  // strongest pixel alone).
  EXPECT_LT(measured.late_offset_px, 0.2);
  EXPECT_LT(measured.late_offset_px, 0.5 * fixed.late_offset_px);
  // Latency of 3 us on average spreads intervals by 4.2 us: measured, and the floor stays.
  const LateRun narrow = track_latent_discs(3.0, 80.0);
  EXPECT_NEAR(narrow.spread_us, 4.24, 1.5);
  EXPECT_EQ(narrow.floor_us, 20.0);
  std::printf(
      "spread %.1f us (floor %.1f), the disc %.2f px off; %.2f px off at a floor of 20; "
      "3 us latency: spread %.1f us\n",
      measured.spread_us, measured.floor_us, measured.late_offset_px, fixed.late_offset_px,
      narrow.spread_us);
}

/// A Gaussian spot of `sigma_px` about (x, y) blinking at `frequency_hz`: each pixel of relative
/// intensity I >= 0.05 fires 1 + 4 I events an edge, 20 us apart, after an exponential latency
/// of mean `latency_us` (1.5 - I), slower towards the rim.
void latent_gaussian_spot(std::vector<Event>& events, double x, double y, double sigma_px,
                          double frequency_hz, double latency_us, double duration_us,
                          std::mt19937& random) {
  const double reach_px = 2.45 * sigma_px;
  const double period_us = 1e6 / frequency_hz;
  for (int py = static_cast<int>(y - reach_px); py <= static_cast<int>(y + reach_px) + 1; ++py)
    for (int px = static_cast<int>(x - reach_px); px <= static_cast<int>(x + reach_px) + 1; ++px) {
      const double d = std::hypot(px - x, py - y);
      if (d > reach_px) continue;
      const double intensity = std::exp(-d * d / (2.0 * sigma_px * sigma_px));
      std::exponential_distribution<double> latency(1.0 / (latency_us * (1.5 - intensity)));
      const int burst = 1 + static_cast<int>(4.0 * intensity);
      for (int n = 0; n * period_us < duration_us; ++n)
        for (const auto& [at_us, polarity] :
             {std::pair{n * period_us, kOn}, std::pair{(n + 0.5) * period_us, kOff}}) {
          const double first_us = 100.0 + at_us + latency(random);
          for (int k = 0; k < burst; ++k)
            events.push_back({static_cast<std::int64_t>(first_us + 20.0 * k),
                              static_cast<std::uint16_t>(px), static_cast<std::uint16_t>(py),
                              polarity});
        }
    }
}

/// The mean distance of a Gaussian spot's LED (2820 Hz, 10 us of latency: a spread below the
/// floor) from its centre over the last 100 ms of 300, beside three small ones.
double gaussian_spot_offset_px(const FrequencyMapConfig& maps, double sigma_px) {
  const std::vector<double> frequencies_hz{1150.0, 1475.0, 1890.0, 2820.0};
  std::mt19937 random(11);
  std::vector<Event> events;
  MarkerModel model;
  model.bodies.push_back({"rig", {}});
  for (std::size_t k = 0; k < 3; ++k)
    latent_disc(events, 20.0 + 40.0 * static_cast<double>(k % 2), 20.0 + 30.0 * (k == 2 ? 1 : 0),
                1.5, frequencies_hz[k], 10.0, 300000.0, random);
  latent_gaussian_spot(events, 60.3, 50.4, sigma_px, frequencies_hz[3], 10.0, 300000.0, random);
  for (std::size_t k = 0; k < frequencies_hz.size(); ++k)
    model.bodies[0].leds.push_back(
        {static_cast<int>(k), frequencies_hz[k], {0.1 * static_cast<double>(k), 0.0, 0.0}});
  MarkerTracker::Config config;
  config.maps = maps;
  const LateRun run = track_late_offset(events, model, config, 60.3, 50.4);
  EXPECT_EQ(run.floor_us, maps.min_period_sigma_us);
  return run.late_offset_px;
}

TEST(MarkerTracker, AGaussianSpotIsCentredBeyondHalfItsPeak) {
  // Each of its pixels makes one transition an edge, however bright: its weights are nearly
  // even, and uneven at random. Grown ring by ring while a ring averages 0.45 of the strongest
  // pixel, the blob takes the spot; at half of it, it stopped well inside.
  const double offset_px = gaussian_spot_offset_px({}, 2.0);
  FrequencyMapConfig half_peak;
  half_peak.lit_ring_share = 0.5;
  half_peak.subpixel_centring_steps = 0;
  const double half_peak_offset_px = gaussian_spot_offset_px(half_peak, 2.0);
  std::printf("Gaussian spot %.3f px off, %.3f at half the peak\n", offset_px, half_peak_offset_px);
  EXPECT_LT(offset_px, 0.15);
  EXPECT_LT(offset_px, 0.5 * half_peak_offset_px);
}

TEST(MarkerTracker, AWindowSmallerThanItsSpotMovesByFractionsOfAPixel) {
  // A spot of sigma 3 px reaches 7.3 px, past the largest blob (13x13): the grown window ends
  // inside it. Centred on a whole pixel, 0.3 and 0.4 px off the spot's middle, it pulls the
  // centroid towards that pixel; moved onto the centroid by a fraction of a pixel, much less.
  const double offset_px = gaussian_spot_offset_px({}, 3.0);
  FrequencyMapConfig whole_pixels;
  whole_pixels.subpixel_centring_steps = 0;
  const double whole_pixels_offset_px = gaussian_spot_offset_px(whole_pixels, 3.0);
  std::printf("sigma 3 px: %.3f px off, %.3f on whole pixels\n", offset_px, whole_pixels_offset_px);
  EXPECT_LT(offset_px, 0.75 * whole_pixels_offset_px);
}

TEST(MarkerTracker, BatchesOfAnySizeGiveTheSameObservations) {
  // The windows, the weights and the measured spread depend on the events alone, not on how
  // they are handed over.
  std::mt19937 random(9);
  std::vector<Event> events;
  MarkerModel model;
  model.bodies.push_back({"rig", {}});
  const std::vector<double> frequencies_hz{1150.0, 1475.0, 1890.0, 2820.0};
  for (std::size_t k = 0; k < frequencies_hz.size(); ++k) {
    latent_disc(events, 15.0 + 20.0 * static_cast<double>(k), 20.0 + 7.0 * static_cast<double>(k),
                2.5, frequencies_hz[k], 40.0, 150000.0, random);
    model.bodies[0].leds.push_back(
        {static_cast<int>(k), frequencies_hz[k], {0.1 * static_cast<double>(k), 0.0, 0.0}});
  }
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  const auto observe = [&](bool whole) {
    MarkerTracker tracker(SensorGeometry{96, 64}, model, MarkerTracker::Config{});
    std::vector<MarkerObservation> seen;
    const auto keep = [&](std::span<const MarkerObservation> o) {
      seen.insert(seen.end(), o.begin(), o.end());
    };
    std::uniform_int_distribution<std::size_t> size(1, 3000);
    for (std::size_t at = 0; at < events.size();) {
      const std::size_t n = whole ? events.size() : std::min(size(random), events.size() - at);
      tracker.add(EventSpan(events).subspan(at, n), keep);
      at += n;
    }
    EXPECT_GT(tracker.interval_spread_us(), 30.0);
    return seen;
  };
  const std::vector<MarkerObservation> whole = observe(true);
  const std::vector<MarkerObservation> pieces = observe(false);
  ASSERT_GT(whole.size(), 400u);
  ASSERT_EQ(whole.size(), pieces.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(whole[i].t_us, pieces[i].t_us) << i;
    EXPECT_EQ(whole[i].marker, pieces[i].marker) << i;
    EXPECT_EQ(whole[i].u_px, pieces[i].u_px) << i;
    EXPECT_EQ(whole[i].v_px, pieces[i].v_px) << i;
    EXPECT_EQ(whole[i].quality, pieces[i].quality) << i;
  }
}

TEST(MarkerTracker, RefusesBadSettings) {
  MarkerModel model;
  model.bodies.push_back({"rig", {{0, 1000.0, {0.1, 0.0, 0.0}}}});
  MarkerTracker::Config config;
  config.tracker.min_weight_share = 1.0;
  EXPECT_THROW(MarkerTracker(SensorGeometry{8, 8}, model, config), ConfigError);
  config = {};
  config.tracker.level_memory_us = 0.0;
  EXPECT_THROW(MarkerTracker(SensorGeometry{8, 8}, model, config), ConfigError);
}

}  // namespace
}  // namespace evmocap::markers
