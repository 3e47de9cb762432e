#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/sim/pixel_model.hpp>
#include <vector>

namespace evmocap::sim {
namespace {

struct Emitted {
  double t_s;
  bool on;
};

PixelConfig ideal_pixel() {
  PixelConfig config;
  config.threshold_on = 0.2;
  config.threshold_off = 0.3;
  config.threshold_sigma = 0.0;
  config.refractory_us = 0.0;
  config.dark_lux = 1e-6;
  return config;
}

std::vector<Emitted> step_response(PixelArray& pixels, double from_lux, double to_lux,
                                   double duration_s) {
  std::vector<Emitted> events;
  pixels.settle(0, from_lux);
  pixels.integrate(0, 0.0, duration_s, to_lux, [&](double t_s, bool on) {
    events.push_back({t_s, on});
  });
  return events;
}

TEST(PixelModel, LogStepOfKThresholdsGivesKEvents) {
  const PixelConfig config = ideal_pixel();
  for (int k = 1; k <= 8; ++k) {
    PixelArray pixels(1, config, 1);
    // Just above k thresholds: the k-th crossing happens in finite time.
    const double up = std::exp((k + 0.05) * config.threshold_on);
    const auto on_events = step_response(pixels, 100.0, 100.0 * up, 0.1);
    ASSERT_EQ(on_events.size(), static_cast<std::size_t>(k)) << "k = " << k;
    for (const Emitted& e : on_events) EXPECT_TRUE(e.on);
    const double down = std::exp(-(k + 0.05) * config.threshold_off);
    PixelArray fresh(1, config, 1);
    const auto off_events = step_response(fresh, 100.0, 100.0 * down, 0.1);
    ASSERT_EQ(off_events.size(), static_cast<std::size_t>(k));
    for (const Emitted& e : off_events) EXPECT_FALSE(e.on);
  }
}

TEST(PixelModel, CrossingTimesFollowTheFirstOrderResponse) {
  const PixelConfig config = ideal_pixel();
  PixelArray pixels(1, config, 1);
  const double lux = 1000.0;
  const double tau = pixels.time_constant_s(lux * std::exp(1.0));
  const auto events = step_response(pixels, lux, lux * std::exp(1.0), 0.1);
  ASSERT_EQ(events.size(), 4u);  // 1.0 / 0.2 = 5 thresholds, the 5th reached only at t = inf
  for (std::size_t n = 0; n < events.size(); ++n) {
    // level(t) = 1 - exp(-t / tau) reaches (n + 1) * 0.2 at t = -tau ln(1 - (n + 1) * 0.2).
    const double expected = -tau * std::log(1.0 - 0.2 * static_cast<double>(n + 1));
    EXPECT_NEAR(events[n].t_s, expected, 1e-9 + 1e-6 * expected);
  }
}

TEST(PixelModel, RefractoryPeriodHoldsAndSwallowsTheChangeWithinIt) {
  PixelConfig config = ideal_pixel();
  config.refractory_us = 100.0;
  PixelArray pixels(1, config, 1);
  // A fast photoreceptor: the step is over within the first refractory period, so only the
  // first threshold is reported (the reference follows the level while held in reset).
  const auto fast = step_response(pixels, 1e5, 1e5 * std::exp(6.05 * 0.2), 0.1);
  ASSERT_EQ(fast.size(), 1u);
  // A slow one (cutoff ~ 16 Hz): every threshold is crossed well after the last refractory
  // period ended, so all six are reported, at least 100 us apart.
  config.cutoff_max_hz = 16.0;
  PixelArray slow_pixels(1, config, 1);
  const auto slow = step_response(slow_pixels, 1e5, 1e5 * std::exp(6.5 * 0.2), 1.0);
  ASSERT_EQ(slow.size(), 6u);
  for (std::size_t n = 1; n < slow.size(); ++n)
    EXPECT_GE(slow[n].t_s - slow[n - 1].t_s, 100e-6 - 1e-12);
  // Whatever the input, two events of a pixel are never closer than the refractory period.
  PixelArray busy(1, config, 1);
  busy.settle(0, 100.0);
  std::vector<double> times;
  for (int k = 0; k < 200; ++k)
    busy.integrate(0, k * 1e-4, (k + 1) * 1e-4, k % 2 == 0 ? 1e6 : 1.0,
                   [&](double t_s, bool) { times.push_back(t_s); });
  ASSERT_GT(times.size(), 20u);
  for (std::size_t n = 1; n < times.size(); ++n) EXPECT_GE(times[n] - times[n - 1], 100e-6 - 1e-12);
}

TEST(PixelModel, NoEventsBelowThreshold) {
  const PixelConfig config = ideal_pixel();
  PixelArray pixels(1, config, 1);
  EXPECT_TRUE(step_response(pixels, 100.0, 100.0 * std::exp(0.19), 1.0).empty());
  EXPECT_TRUE(step_response(pixels, 100.0, 100.0 * std::exp(-0.29), 1.0).empty());
}

TEST(PixelModel, BandwidthRisesWithLight) {
  const PixelConfig config = ideal_pixel();
  const PixelArray pixels(1, config, 1);
  EXPECT_GT(pixels.time_constant_s(10.0), 10.0 * pixels.time_constant_s(10000.0));
  // At the half point the cutoff is half the maximum.
  EXPECT_NEAR(pixels.time_constant_s(config.cutoff_half_lux),
              1.0 / (2.0 * M_PI * (config.cutoff_max_hz / 2.0 + 1.0)), 1e-12);
}

TEST(PixelModel, ThresholdMismatchHasTheConfiguredSpread) {
  PixelConfig config = ideal_pixel();
  config.threshold_sigma = 0.02;
  const PixelArray pixels(20000, config, 7);
  double sum = 0.0;
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    sum += pixels.threshold_on(i);
    sum_sq += pixels.threshold_on(i) * pixels.threshold_on(i);
  }
  const double mean = sum / 20000.0;
  const double sigma = std::sqrt(sum_sq / 20000.0 - mean * mean);
  EXPECT_NEAR(mean, 0.2, 0.001);
  EXPECT_NEAR(sigma, 0.02, 0.001);
}

}  // namespace
}  // namespace evmocap::sim
