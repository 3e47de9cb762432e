#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/markers/frequency_maps.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <map>
#include <random>

namespace evmocap::markers {
namespace {

/// A pixel blinking at `frequency_hz`: ON at each rise, OFF at each fall.
void blink(std::vector<Event>& events, std::uint16_t x, std::uint16_t y, double frequency_hz,
           std::int64_t until_us) {
  const double period_us = 1e6 / frequency_hz;
  for (int n = 0;; ++n) {
    const auto rise = static_cast<std::int64_t>(n * period_us);
    if (rise >= until_us) break;
    events.push_back({rise, x, y, kOn});
    events.push_back({rise + static_cast<std::int64_t>(period_us / 2), x, y, kOff});
  }
}

TEST(FrequencyMaps, EachBlinkingPixelLightsItsOwnMap) {
  std::vector<Event> events;
  blink(events, 10, 20, 740.0, 20000);
  blink(events, 11, 20, 740.0, 20000);
  blink(events, 40, 30, 1610.0, 20000);
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  FrequencyMapConfig config;
  config.window_us = 5000;
  FrequencyMaps maps(SensorGeometry{64, 48}, {740.0, 1030.0, 1320.0, 1610.0}, config);
  std::vector<Candidate> found;
  maps.add(events, [&](std::int64_t, std::span<const Candidate> c) {
    found.insert(found.end(), c.begin(), c.end());
  });
  ASSERT_FALSE(found.empty());
  std::map<std::size_t, int> per_target;
  for (const Candidate& c : found) {
    ++per_target[c.target];
    if (c.target == 0) {
      EXPECT_NEAR(c.u_px, 10.5, 1e-6);  // the centroid of the two pixels
      EXPECT_NEAR(c.v_px, 20.0, 1e-6);
    } else {
      EXPECT_EQ(c.target, 3u);
      EXPECT_NEAR(c.u_px, 40.0, 1e-6);
    }
  }
  EXPECT_EQ(per_target[1], 0);
  EXPECT_EQ(per_target[2], 0);
  EXPECT_GE(per_target[0], 3);
  EXPECT_GE(per_target[3], 3);
}

TEST(FrequencyMaps, EachWindowWeighsOnlyItsOwnTransitions) {
  // A blinks at 1 kHz for three 1 ms windows; B, at 2 kHz, starts in the fourth and takes the
  // row A had (rows are handed out afresh each window and not cleared in between).
  std::vector<Event> events;
  blink(events, 1, 1, 1000.0, 3000);
  std::vector<Event> b;
  blink(b, 5, 5, 2000.0, 1000);
  for (Event e : b) {
    e.t_us += 3000;
    events.push_back(e);
  }
  FrequencyMapConfig config;
  config.window_us = 1000;
  FrequencyMaps maps(SensorGeometry{16, 16}, {1000.0, 2000.0}, config);
  ASSERT_TRUE(maps.dense_table());
  maps.add(events, [](std::int64_t, std::span<const Candidate>) {});
  // The fourth window so far: B's one full period since its first fall (at 3,250 and 3,750 us).
  EXPECT_FLOAT_EQ(maps.weight(1, 5, 5), 1.0f);
  EXPECT_FLOAT_EQ(maps.weight(0, 5, 5), 0.0f);  // nothing of A's 1 kHz weights
  EXPECT_FLOAT_EQ(maps.weight(0, 1, 1), 0.0f);
}

TEST(FrequencyMaps, SixLedsInOneGridCellEachLightTheirOwnMap) {
  // Six targets: more than one block of map lanes, the last one partly filled; all six LEDs in
  // one 8x8 grid cell, whose strongest pixel is found per map, 3 px apart so that no blob
  // holds another LED's pixel.
  const std::vector<double> frequencies_hz{700.0, 1000.0, 1300.0, 1600.0, 1900.0, 2300.0};
  const auto x_of = [](std::size_t k) { return static_cast<std::uint16_t>(8 + 3 * (k % 3)); };
  const auto y_of = [](std::size_t k) { return static_cast<std::uint16_t>(8 + 3 * (k / 3)); };
  std::vector<Event> events;
  for (std::size_t k = 0; k < frequencies_hz.size(); ++k)
    blink(events, x_of(k), y_of(k), frequencies_hz[k], 20000);
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  FrequencyMapConfig config;
  config.window_us = 5000;
  FrequencyMaps maps(SensorGeometry{64, 48}, frequencies_hz, config);
  std::map<std::size_t, int> per_target;
  maps.add(events, [&](std::int64_t, std::span<const Candidate> found) {
    for (const Candidate& c : found) {
      ++per_target[c.target];
      EXPECT_NEAR(c.u_px, x_of(c.target), 1e-6) << "target " << c.target;
      EXPECT_NEAR(c.v_px, y_of(c.target), 1e-6) << "target " << c.target;
    }
  });
  for (std::size_t k = 0; k < frequencies_hz.size(); ++k)
    EXPECT_GE(per_target[k], 3) << "target " << k;
}

TEST(FrequencyMaps, AMissedEdgeStillCountsAtTheRightFrequency) {
  // Every other blink missing: intervals of two periods of 1610 Hz (an apparent 805 Hz).
  std::vector<Event> events;
  const double period_us = 1e6 / 1610.0;
  for (int n = 0; n < 40; n += 2) {
    const auto rise = static_cast<std::int64_t>(n * period_us);
    events.push_back({rise, 5, 5, kOn});
    events.push_back({rise + 300, 5, 5, kOff});
  }
  FrequencyMapConfig config;
  config.window_us = 30000;
  FrequencyMaps maps(SensorGeometry{16, 16}, {740.0, 1610.0}, config);
  std::vector<Candidate> found;
  maps.add(events, [&](std::int64_t, std::span<const Candidate> c) {
    found.insert(found.end(), c.begin(), c.end());
  });
  events = {{40000, 0, 0, kOn}};  // closes the window
  maps.add(events, [&](std::int64_t, std::span<const Candidate> c) {
    found.insert(found.end(), c.begin(), c.end());
  });
  ASSERT_FALSE(found.empty());
  double weight_740 = 0.0;
  double weight_1610 = 0.0;
  for (const Candidate& c : found) (c.target == 0 ? weight_740 : weight_1610) += c.weight;
  // 1242 us is 2.0 sigma from 740 Hz's period but exactly two of 1610 Hz's.
  EXPECT_GT(weight_1610, 3.0 * weight_740);
}

/// A blob of 3x3 pixels blinking at `frequency_hz`, each edge up to `jitter_us` early or late.
void jittery_blob(std::vector<Event>& events, std::uint16_t x, std::uint16_t y, double frequency_hz,
                  double jitter_us, std::int64_t until_us, std::mt19937& random) {
  std::uniform_real_distribution<double> jitter(-jitter_us, jitter_us);
  const double period_us = 1e6 / frequency_hz;
  for (int n = 0; n * period_us < static_cast<double>(until_us); ++n)
    for (std::uint16_t dy = 0; dy < 3; ++dy)
      for (std::uint16_t dx = 0; dx < 3; ++dx) {
        const double rise = n * period_us + jitter(random);
        const double fall = rise + period_us / 2 + jitter(random);
        if (rise >= 0)
          events.push_back(
              {static_cast<std::int64_t>(rise), std::uint16_t(x + dx), std::uint16_t(y + dy), kOn});
        events.push_back(
            {static_cast<std::int64_t>(fall), std::uint16_t(x + dx), std::uint16_t(y + dy), kOff});
      }
}

std::vector<Candidate> candidates_of(std::vector<Event> events, std::vector<double> frequencies_hz,
                                     FrequencyMapConfig config) {
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  FrequencyMaps maps(SensorGeometry{64, 48}, std::move(frequencies_hz), config);
  std::vector<Candidate> found;
  maps.add(events, [&](std::int64_t, std::span<const Candidate> c) {
    found.insert(found.end(), c.begin(), c.end());
  });
  return found;
}

TEST(FrequencyMaps, SixteenLedsFourToAGridCellEachLightTheirOwnMap) {
  // Sixteen targets: rows of one AVX-512 vector, which both the weighing and the search for
  // each grid cell's strongest pixel then take whole where the CPU has it. Frequencies 8 sigma
  // apart; the LEDs on a 4 px lattice, four to each 8x8 grid cell.
  std::vector<double> frequencies_hz;
  for (int k = 0; k < 16; ++k) frequencies_hz.push_back(600.0 + 250.0 * k);
  const auto x_of = [](std::size_t k) { return static_cast<std::uint16_t>(16 + 4 * (k % 4)); };
  const auto y_of = [](std::size_t k) { return static_cast<std::uint16_t>(8 + 4 * (k / 4)); };
  std::vector<Event> events;
  for (std::size_t k = 0; k < frequencies_hz.size(); ++k)
    blink(events, x_of(k), y_of(k), frequencies_hz[k], 20000);
  FrequencyMapConfig config;
  config.window_us = 5000;
  const std::vector<Candidate> found = candidates_of(events, frequencies_hz, config);
  std::map<std::size_t, int> per_target;
  for (const Candidate& c : found) {
    ++per_target[c.target];
    EXPECT_NEAR(c.u_px, x_of(c.target), 1e-6) << "target " << c.target;
    EXPECT_NEAR(c.v_px, y_of(c.target), 1e-6) << "target " << c.target;
  }
  for (std::size_t k = 0; k < frequencies_hz.size(); ++k)
    EXPECT_EQ(per_target[k], 3) << "target " << k;  // one per closed window
}

TEST(FrequencyMaps, DenseAndSparseWeightTablesWeighAlikeAtEveryRowWidth) {
  // The same LEDs with and without a 20 Hz target, whose intervals up to a second make the
  // table too large to keep dense: the 740 and 1610 Hz maps must come out the same. Extra
  // targets above 2 kHz, where no LED blinks, widen the rows from 4 to 32 targets, each width
  // weighed by its own unrolled loop (20 by the general one).
  std::mt19937 random(5);
  std::vector<Event> events;
  jittery_blob(events, 10, 10, 740.0, 40.0, 30000, random);
  jittery_blob(events, 40, 30, 1610.0, 20.0, 30000, random);
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  FrequencyMapConfig config;
  config.window_us = 5000;
  config.exclusive_rivals = false;
  const auto found = [&](FrequencyMaps& maps) {
    std::vector<Candidate> candidates;
    maps.add(events, [&](std::int64_t, std::span<const Candidate> c) {
      for (const Candidate& candidate : c)
        if (candidate.target < 2) candidates.push_back(candidate);
    });
    return candidates;
  };
  for (const std::size_t extra : {0u, 4u, 8u, 12u, 16u, 20u, 28u}) {
    SCOPED_TRACE(extra + 2);
    std::vector<double> frequencies_hz = {740.0, 1610.0};
    std::vector<double> sparse_hz = {740.0, 1610.0, 20.0};
    for (std::size_t k = 0; k < extra; ++k) {
      frequencies_hz.push_back(2200.0 + 150.0 * static_cast<double>(k));
      sparse_hz.push_back(frequencies_hz.back());
    }
    FrequencyMaps dense(SensorGeometry{64, 48}, frequencies_hz, config);
    FrequencyMaps sparse(SensorGeometry{64, 48}, sparse_hz, config);
    ASSERT_TRUE(dense.dense_table());
    ASSERT_FALSE(sparse.dense_table());
    const std::vector<Candidate> from_dense = found(dense);
    const std::vector<Candidate> from_sparse = found(sparse);
    ASSERT_GE(from_dense.size(), 10u);
    ASSERT_EQ(from_dense.size(), from_sparse.size());
    for (std::size_t k = 0; k < from_dense.size(); ++k) {
      EXPECT_EQ(from_dense[k].t_us, from_sparse[k].t_us);
      EXPECT_EQ(from_dense[k].target, from_sparse[k].target);
      EXPECT_EQ(from_dense[k].u_px, from_sparse[k].u_px);
      EXPECT_EQ(from_dense[k].v_px, from_sparse[k].v_px);
      EXPECT_EQ(from_dense[k].weight, from_sparse[k].weight);
    }
    // Jittered intervals weigh less than 1 each: the sums are not whole counts.
    EXPECT_NE(from_dense.front().weight, std::round(from_dense.front().weight));
  }
}

/// How many 1 ms windows of 300 ms of one pixel blinking at `frequency_hz` give a candidate
/// there (beside a second target at `other_hz`).
int windows_found_on_one_pixel(double frequency_hz, double other_hz) {
  constexpr std::uint16_t kX = 20;
  constexpr std::uint16_t kY = 12;
  std::vector<Event> events;
  blink(events, kX, kY, frequency_hz, 300000);
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  FrequencyMaps maps(SensorGeometry{48, 32}, {frequency_hz, other_hz});
  int found = 0;
  maps.add(events, [&](std::int64_t, std::span<const Candidate> candidates) {
    for (const Candidate& c : candidates)
      if (c.target == 0 && c.u_px == kX && c.v_px == kY) ++found;
  });
  return found;
}

TEST(FrequencyMaps, AnLedTooSlowForTwoTransitionsAWindowIsFoundOnOnePixel) {
  // At 450 Hz a pixel changes every 1.11 ms: at most one transition in a 1 ms window, which
  // weighs under min_weight (1.5). A far LED lighting one pixel is still found, in most of the
  // 300 windows.
  EXPECT_GT(windows_found_on_one_pixel(450.0, 1200.0), 200);
  // At 150 Hz the band of 30 Hz is a fifth of the frequency: intervals of clutter fall in it
  // often, and one transition is not enough.
  EXPECT_EQ(windows_found_on_one_pixel(150.0, 1200.0), 0);
}

/// Windows of 300 ms of a pixel blinking at 1610 Hz (a far LED), its times rounded down to
/// 100 us (as a generator rendering 10,000 frames a second stamps them), that give a candidate
/// there.
int windows_found_with_times_of_a_100_us_tick(double timestamp_resolution_us) {
  std::vector<Event> events;
  blink(events, 21, 13, 1610.0, 300000);
  for (Event& e : events) e.t_us = e.t_us / 100 * 100;
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  FrequencyMapConfig config;
  config.min_period_sigma_us = 0.0;  // the thesis' tolerance alone, to see the tick's
  FrequencyMaps maps(SensorGeometry{48, 32}, {740.0, 1030.0, 1320.0, 1610.0}, config);
  maps.set_timestamp_resolution_us(timestamp_resolution_us);
  int found = 0;
  maps.add(events, [&](std::int64_t, std::span<const Candidate> candidates) {
    for (const Candidate& c : candidates)
      if (c.target == 3 && c.u_px == 21.0 && c.v_px == 13.0) ++found;
  });
  return found;
}

TEST(FrequencyMaps, TimesOfACoarseTickWidenThePeriodTolerance) {
  // 1610 Hz is a period of 621 us, 11.6 us of tolerance at 30 Hz; times rounded to 100 us make
  // its intervals 600 or 700 us.
  FrequencyMapConfig config;
  config.min_period_sigma_us = 0.0;
  FrequencyMaps maps(SensorGeometry{8, 8}, {740.0, 1610.0}, config);
  EXPECT_NEAR(maps.period_sigma_us(1), 621.1 * 30.0 / 1610.0, 0.01);
  maps.set_timestamp_resolution_us(100.0);
  EXPECT_NEAR(maps.period_sigma_us(1), 100.0 / std::sqrt(6.0), 1e-9);
  EXPECT_NEAR(maps.period_sigma_us(0), 1351.4 * 30.0 / 740.0, 0.01);  // already wider
  EXPECT_THROW(maps.set_timestamp_resolution_us(0.0), ConfigError);
  EXPECT_LT(windows_found_with_times_of_a_100_us_tick(1.0), 30);
  EXPECT_GT(windows_found_with_times_of_a_100_us_tick(100.0), 200);
}

/// Mean distance of the candidates from the centroid of an LED disc whose pixels fire each edge
/// after an exponential latency (mean `latency_us`): 2820 Hz, radius 3.5 px.
double disc_offset_px(double latency_us, const FrequencyMapConfig& config) {
  std::mt19937 random(11);
  std::exponential_distribution<double> latency(1.0 / latency_us);
  const double period_us = 1e6 / 2820.0;
  std::vector<Event> events;
  double sum_x = 0.0, sum_y = 0.0;
  int pixels = 0;
  for (int y = 10; y < 30; ++y)
    for (int x = 20; x < 40; ++x) {
      if (std::hypot(x - 30.4, y - 20.3) > 3.5) continue;
      sum_x += x;
      sum_y += y;
      ++pixels;
      for (int n = 0; n * period_us < 40000.0; ++n) {
        const auto at = [&](double t, std::uint8_t polarity) {
          events.push_back({static_cast<std::int64_t>(t + latency(random)),
                            static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                            polarity});
        };
        at(n * period_us, kOn);
        at((n + 0.5) * period_us, kOff);
      }
    }
  double offset_px = 0.0;
  int found = 0;
  for (const Candidate& c : candidates_of(events, {1150.0, 2820.0}, config)) {
    if (c.target != 1) continue;
    offset_px += std::hypot(c.u_px - sum_x / pixels, c.v_px - sum_y / pixels);
    ++found;
  }
  EXPECT_GE(found, 30);
  return found > 0 ? offset_px / found : 100.0;
}

TEST(FrequencyMaps, LatencySpreadBeyondTheThesisToleranceIsAllowedFor) {
  // At 2820 Hz 30 Hz is 3.8 us of period; 10 us of mean latency spreads intervals by 14 us.
  FrequencyMapConfig thesis;
  thesis.min_period_sigma_us = 0.0;
  const FrequencyMapConfig floored;
  EXPECT_NEAR(FrequencyMaps(SensorGeometry{8, 8}, {1150.0, 2820.0}, thesis).period_sigma_us(1),
              354.6 * 30.0 / 2820.0, 0.01);
  EXPECT_EQ(FrequencyMaps(SensorGeometry{8, 8}, {1150.0, 2820.0}).period_sigma_us(1), 20.0);
  // A neighbour 3.7 us of period away keeps the two at least two tolerances apart.
  EXPECT_NEAR(FrequencyMaps(SensorGeometry{8, 8}, {2820.0, 2850.0}).period_sigma_us(0),
              354.6 * 30.0 / 2820.0, 0.01);
  EXPECT_NEAR(FrequencyMaps(SensorGeometry{8, 8}, {2820.0, 2900.0}).period_sigma_us(0),
              0.5 * (1e6 / 2820.0 - 1e6 / 2900.0), 1e-9);
  FrequencyMapConfig negative;
  negative.min_period_sigma_us = -1.0;
  EXPECT_THROW(FrequencyMaps(SensorGeometry{8, 8}, {2820.0}, negative), ConfigError);
  // The disc's pixels weigh at random at the thesis' tolerance, and its blob stops inside it.
  const double thesis_px = disc_offset_px(10.0, thesis);
  const double floored_px = disc_offset_px(10.0, floored);
  EXPECT_GT(thesis_px, 0.5);
  EXPECT_LT(floored_px, 0.25);
  std::printf("disc of 3.5 px at 2820 Hz, 10 us latency: %.2f px off, %.2f px with the floor\n",
              thesis_px, floored_px);
}

/// A 3x3 LED from (x, y) whose pixels fire each edge after an exponential latency of mean
/// `latency_us`.
void latent_blob(std::vector<Event>& events, std::uint16_t x, std::uint16_t y, double frequency_hz,
                 double latency_us, std::int64_t until_us, std::mt19937& random) {
  std::exponential_distribution<double> latency(1.0 / latency_us);
  const double period_us = 1e6 / frequency_hz;
  for (int n = 0; n * period_us < static_cast<double>(until_us); ++n)
    for (std::uint16_t dy = 0; dy < 3; ++dy)
      for (std::uint16_t dx = 0; dx < 3; ++dx)
        for (const auto& [at_us, polarity] :
             {std::pair{n * period_us, kOn}, std::pair{(n + 0.5) * period_us, kOff}})
          events.push_back({static_cast<std::int64_t>(at_us + latency(random)),
                            std::uint16_t(x + dx), std::uint16_t(y + dy), polarity});
}

/// FrequencyMaps over 3x3 LEDs at (4 + 12 k, 4 + 8 k), one per frequency, each edge 20 us late
/// on average, watching the LEDs every window.
FrequencyMaps watched_maps(const std::vector<double>& frequencies_hz) {
  std::mt19937 random(3);
  std::vector<Event> events;
  std::vector<FrequencyMaps::WatchedLed> leds;
  for (std::size_t k = 0; k < frequencies_hz.size(); ++k) {
    const auto x = static_cast<std::uint16_t>(4 + 12 * k);
    const auto y = static_cast<std::uint16_t>(4 + 8 * k);
    latent_blob(events, x, y, frequencies_hz[k], 20.0, 200000, random);
    leds.push_back({k, x + 1.0, y + 1.0});
  }
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  FrequencyMaps maps(SensorGeometry{64, 48}, frequencies_hz);
  maps.add(events, [&](std::int64_t, std::span<const Candidate>) { maps.watch_leds(leds); });
  return maps;
}

TEST(FrequencyMaps, WatchedLedsMeasureTheSpreadOfTheirIntervals) {
  // The difference of two exponential latencies of mean 20 us: a Laplace distribution of
  // standard deviation 20 sqrt(2) = 28.3 us.
  const FrequencyMaps apart = watched_maps({1150.0, 2820.0});
  EXPECT_NEAR(apart.interval_spread_us(), 28.3, 4.0);
  EXPECT_NEAR(apart.period_floor_us(), apart.interval_spread_us(),
              0.1 * apart.interval_spread_us());
  EXPECT_EQ(apart.period_sigma_us(1), apart.period_floor_us());
  // 60 Hz apart at 2.1 kHz, the periods are 13 us apart: intervals count only 6.6 us either
  // side, where a spread of 28 us looks even. No spread is measured, and the floor stays.
  const FrequencyMaps near = watched_maps({2100.0, 2160.0});
  EXPECT_EQ(near.interval_spread_us(), 0.0);
  EXPECT_EQ(near.period_floor_us(), 20.0);
  // With those beside an LED far from them, the spread is the far one's: the near ones reach
  // too little to take part.
  const FrequencyMaps mixed = watched_maps({1150.0, 2100.0, 2130.0, 2160.0, 2190.0});
  EXPECT_NEAR(mixed.interval_spread_us(), 28.3, 4.0);
  FrequencyMapConfig below;
  below.max_period_sigma_us = 10.0;
  EXPECT_THROW(FrequencyMaps(SensorGeometry{8, 8}, {2820.0}, below), ConfigError);
}

TEST(FrequencyMaps, AnLedOutOfViewDoesNotTakeItsNeighboursBlob) {
  // A 2200 Hz LED with 8 us of timing jitter weighs enough in the map of 2300 Hz (3.5 sigma
  // away) to be its candidate, when the 2300 Hz LED is out of view.
  std::mt19937 random(7);
  std::vector<Event> events;
  jittery_blob(events, 10, 10, 2200.0, 8.0, 20000, random);
  FrequencyMapConfig config;
  config.window_us = 2000;
  const auto count = [](const std::vector<Candidate>& found, std::size_t target) {
    return std::count_if(found.begin(), found.end(),
                         [&](const Candidate& c) { return c.target == target; });
  };
  config.exclusive_rivals = false;
  const std::vector<Candidate> shared = candidates_of(events, {2200.0, 2300.0}, config);
  ASSERT_GE(count(shared, 1), 5);  // without exclusion: the 2300 Hz map takes the blob
  config.exclusive_rivals = true;
  const std::vector<Candidate> exclusive = candidates_of(events, {2200.0, 2300.0}, config);
  EXPECT_EQ(count(exclusive, 1), 0);
  EXPECT_EQ(count(exclusive, 0), count(shared, 0));
  for (const Candidate& c : exclusive) EXPECT_NEAR(c.u_px, 11.0, 0.2);

  // With both in view, each LED is its own map's candidate.
  jittery_blob(events, 40, 30, 2300.0, 8.0, 20000, random);
  const std::vector<Candidate> both = candidates_of(events, {2200.0, 2300.0}, config);
  for (const Candidate& c : both) EXPECT_NEAR(c.u_px, c.target == 0 ? 11.0 : 41.0, 0.2);
  EXPECT_GE(count(both, 0), 9);
  EXPECT_GE(count(both, 1), 9);
}

/// The events 250 us later, after one at t = 0 far away that starts the first window: the
/// blink edges fall away from the windows' ends.
std::vector<Event> away_from_window_ends(std::vector<Event> events) {
  for (Event& e : events) e.t_us += 250;
  events.push_back({0, 1, 1, kOn});
  return events;
}

/// Mean distance of the 1000 Hz candidates from (30, 20).
double mean_offset_px(const std::vector<Candidate>& found) {
  double offset_px = 0.0;
  int n = 0;
  for (const Candidate& c : found) {
    if (c.target != 0) continue;
    offset_px += std::hypot(c.u_px - 30.0, c.v_px - 20.0);
    ++n;
  }
  EXPECT_GE(n, 15);
  return n > 0 ? offset_px / n : 100.0;
}

/// mean_offset_px of the 1000 Hz candidates (edges away from the windows' ends) with the blob
/// refined, and with the 5x5 blob alone.
std::pair<double, double> offsets_refined_and_fixed(const std::vector<Event>& events) {
  const std::vector<Event> shifted = away_from_window_ends(events);
  FrequencyMapConfig config;
  const double refined_px = mean_offset_px(candidates_of(shifted, {1000.0}, config));
  config.max_centroid_radius_px = config.centroid_radius_px;
  return {refined_px, mean_offset_px(candidates_of(shifted, {1000.0}, config))};
}

TEST(FrequencyMaps, AWideSpotIsCentredOnItsMiddleNotOnItsStrongestPixel) {
  // A defocused or near LED: a disc of radius 4 px, every pixel of it alike, so the strongest
  // pixel is any of its pixels (the first in row order); a 5x5 blob around it is off-centre.
  std::mt19937 random(11);
  std::vector<Event> events;
  for (int dy = -4; dy <= 4; ++dy)
    for (int dx = -4; dx <= 4; ++dx)
      if (dx * dx + dy * dy <= 16) {
        std::vector<Event> pixel;
        jittery_blob(pixel, 0, 0, 1000.0, 5.0, 20000, random);
        for (Event e : pixel)
          if (e.x == 0 && e.y == 0) {
            e.x = static_cast<std::uint16_t>(30 + dx);
            e.y = static_cast<std::uint16_t>(20 + dy);
            events.push_back(e);
          }
      }
  const auto [refined_px, fixed_px] = offsets_refined_and_fixed(events);
  std::printf("wide spot: %.2f px off its middle, %.2f px with a fixed 5x5 blob\n", refined_px,
              fixed_px);
  EXPECT_LT(refined_px, 0.3);
  EXPECT_GT(fixed_px, 1.0);
}

TEST(FrequencyMaps, ASpotBesideAWeaklyLitAreaDoesNotGrowIntoIt) {
  // A propeller disc beside an LED: its pixels blink at half the LED's frequency, each weighing
  // a quarter of the LED's pixels (half the transitions, at the missed-edge alias weight).
  std::mt19937 random(12);
  std::vector<Event> events;
  jittery_blob(events, 29, 19, 1000.0, 5.0, 20000, random);  // 3x3 around (30, 20)
  for (std::uint16_t x = 33; x < 42; x += 3)
    for (std::uint16_t y = 14; y < 27; y += 3)
      jittery_blob(events, x, y, 500.0, 5.0, 20000, random);
  const auto [refined_px, fixed_px] = offsets_refined_and_fixed(events);
  std::printf("spot beside a lit area: %.2f px off, %.2f px with a fixed 5x5 blob\n", refined_px,
              fixed_px);
  EXPECT_LT(refined_px, 0.1);
  EXPECT_LT(refined_px, fixed_px + 0.02);
}

/// Windows with a candidate of target 0 within 1 px of (x, y).
int windows_found_at(const std::vector<Candidate>& found, double x, double y) {
  std::vector<std::int64_t> windows;
  for (const Candidate& c : found)
    if (c.target == 0 && std::hypot(c.u_px - x, c.v_px - y) < 1.0) windows.push_back(c.t_us);
  return static_cast<int>(std::unique(windows.begin(), windows.end()) - windows.begin());
}

TEST(FrequencyMaps, HotPixelsDoNotHideAnLedOfWeakerPixels) {
  // An LED slower than the window: each of its pixels has at most one transition a window, so
  // it weighs at most 1. Hot pixels fire at 2 kHz with random polarity; now and then two of a
  // hot pixel's intervals fall near the LED's period, and that one pixel weighs more than any
  // of the LED's. The LED's blob still weighs several times more.
  std::mt19937 random(13);
  std::vector<Event> led;
  jittery_blob(led, 30, 20, 410.0, 5.0, 100000, random);  // 3x3 around (31, 21)
  std::vector<Event> noisy = led;
  std::exponential_distribution<double> gap_us(2000.0 / 1e6);
  std::bernoulli_distribution on(0.5);
  std::uniform_int_distribution<int> column(0, 63);
  std::uniform_int_distribution<int> row(0, 47);
  for (int hot = 0; hot < 60; ++hot) {
    const auto x = static_cast<std::uint16_t>(column(random));
    const auto y = static_cast<std::uint16_t>(row(random));
    if (std::abs(x - 31) < 5 && std::abs(y - 21) < 5) continue;
    for (double t_us = gap_us(random); t_us < 100000.0; t_us += gap_us(random))
      noisy.push_back({static_cast<std::int64_t>(t_us), x, y, on(random) ? kOn : kOff});
  }
  const int alone = windows_found_at(candidates_of(led, {410.0}, {}), 31.0, 21.0);
  const int among_hot_pixels = windows_found_at(candidates_of(noisy, {410.0}, {}), 31.0, 21.0);
  std::printf("LED found in %d windows alone, %d among hot pixels\n", alone, among_hot_pixels);
  EXPECT_GE(alone, 60);
  EXPECT_GE(among_hot_pixels, alone * 9 / 10);
}

TEST(FrequencyMaps, BadSettingsAreRefused) {
  EXPECT_THROW(FrequencyMaps(SensorGeometry{8, 8}, {}), ConfigError);
  EXPECT_THROW(FrequencyMaps(SensorGeometry{8, 8}, {-3.0}), ConfigError);
  FrequencyMapConfig config;
  config.window_us = 0;
  EXPECT_THROW(FrequencyMaps(SensorGeometry{8, 8}, {100.0}, config), ConfigError);
  config = {};
  config.max_centroid_radius_px = config.centroid_radius_px - 1;
  EXPECT_THROW(FrequencyMaps(SensorGeometry{8, 8}, {100.0}, config), ConfigError);
  config = {};
  config.cell_support_peaks = 0.5;
  EXPECT_THROW(FrequencyMaps(SensorGeometry{8, 8}, {100.0}, config), ConfigError);
}

TEST(FrequencyMaps, FindsTheSimulatedLedsWithinAPixelOfTheirGroundTruth) {
  sim::Scenario scenario =
      sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) + "/thesis-hover.yaml");
  scenario.duration_s = 0.5;
  sim::Simulator simulator(scenario);
  struct Truth final : sim::GroundTruthSink {
    std::map<std::pair<std::int64_t, int>, Eigen::Vector2d> pixels;
    void on_pose(double, std::size_t, const RigidTransform&, const RigidTransform&) override {}
    void on_box(double, std::size_t, const sim::BoxTruth&) override {}
    void on_led(double t_s, std::size_t, int id, const Eigen::Vector2d& p, bool) override {
      pixels[{std::llround(t_s * 1000.0), id}] = p;
    }
  } truth;
  std::vector<Event> events;
  simulator.run([&](EventSpan batch) { events.insert(events.end(), batch.begin(), batch.end()); },
                &truth);
  FrequencyMaps maps(simulator.geometry(), {740.0, 1030.0, 1320.0, 1610.0});
  double worst = 0.0;
  int checked = 0;
  maps.add(events, [&](std::int64_t, std::span<const Candidate> candidates) {
    for (std::size_t target = 0; target < 4; ++target) {
      const Candidate* best = nullptr;
      for (const Candidate& c : candidates)
        if (c.target == target && (best == nullptr || c.weight > best->weight)) best = &c;
      if (best == nullptr || best->t_us < 20000) continue;
      // The window covers the last 1 ms: compare with the ground truth in its middle.
      const auto it = truth.pixels.find({(best->t_us - 500) / 1000, static_cast<int>(target)});
      ASSERT_NE(it, truth.pixels.end());
      worst = std::max(worst, (Eigen::Vector2d(best->u_px, best->v_px) - it->second).norm());
      ++checked;
    }
  });
  EXPECT_GT(checked, 4 * 200);
  EXPECT_LT(worst, 1.0);
}

}  // namespace
}  // namespace evmocap::markers
