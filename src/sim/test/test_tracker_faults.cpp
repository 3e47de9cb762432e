#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/sim/tracker_faults.hpp>
#include <evmocap/sim/tracker_flight.hpp>
#include <map>
#include <numbers>

namespace evmocap::sim {
namespace {

const TrackerFlight& flight() {
  static const TrackerFlight f = [] {
    TrackerFlightConfig config;
    config.duration_s = 120.0;
    return simulate_tracker_flight(config, 7);
  }();
  return f;
}

std::map<ObservationFault, double> count(const std::vector<FaultyObservation>& faulty) {
  std::map<ObservationFault, double> counts;
  for (const FaultyObservation& f : faulty) ++counts[f.fault];
  return counts;
}

TEST(TrackerFlight, SeesTheThesisGeometryAsRowsOfExactProjections) {
  const TrackerFlight& f = flight();
  ASSERT_GT(f.observations.size(), 20000u);
  // Rows every ~10 ms, four LEDs each when all are in view.
  std::map<std::int64_t, std::vector<const MarkerObservation*>> rows;
  for (const MarkerObservation& o : f.observations) rows[o.t_us].push_back(&o);
  EXPECT_GT(rows.size(), 8000u);
  std::vector<double> side_px;
  for (const auto& [t_us, row] : rows) {
    const auto pose = f.camera_from_body.at(static_cast<double>(t_us) * 1e-6);
    ASSERT_TRUE(pose);
    EXPECT_GT(pose->translation().z(), 0.6);
    EXPECT_LT(pose->translation().z(), 1.9);
    for (const MarkerObservation* o : row) {
      const auto& led = f.model.bodies[0].leds[static_cast<std::size_t>(o->marker)];
      const auto pixel = f.camera.project(*pose * led.position_m);
      ASSERT_TRUE(pixel);
      EXPECT_NEAR(pixel->x(), o->u_px, 1e-3);  // its time rounded to the microsecond
      EXPECT_NEAR(pixel->y(), o->v_px, 1e-3);
    }
    if (row.size() == 4)
      side_px.push_back(std::hypot(row[0]->u_px - row[1]->u_px, row[0]->v_px - row[1]->v_px));
  }
  const auto middle = side_px.begin() + static_cast<std::ptrdiff_t>(side_px.size() / 2);
  std::nth_element(side_px.begin(), middle, side_px.end());
  const double median_side_px = side_px[side_px.size() / 2];
  EXPECT_GT(median_side_px, 11.0);  // the thesis: about 15 px apart
  EXPECT_LT(median_side_px, 19.0);
  // The camera is a little off the vertical, and the drone flips now and then (its LEDs face
  // away for part of each flip).
  const double tilt_deg =
      std::acos(-f.gravity_camera_mps2.normalized().z()) * 180.0 / std::numbers::pi;
  EXPECT_NEAR(tilt_deg, 3.0, 1e-6);
  ASSERT_GE(f.flips_s.size(), 5u);
  for (const auto& [start, end] : f.flips_s) {
    const auto mid_flip = rows.lower_bound(static_cast<std::int64_t>((start + end) / 2.0 * 1e6));
    ASSERT_NE(mid_flip, rows.end());
    EXPECT_GT(static_cast<double>(mid_flip->first) * 1e-6, end - 0.2) << "LEDs seen mid-flip";
  }
}

TEST(TrackerFlight, IsTheSameForASeedAndChecksItsSettings) {
  TrackerFlightConfig config;
  config.duration_s = 5.0;
  const TrackerFlight a = simulate_tracker_flight(config, 3);
  const TrackerFlight b = simulate_tracker_flight(config, 3);
  ASSERT_EQ(a.observations.size(), b.observations.size());
  for (std::size_t i = 0; i < a.observations.size(); ++i)
    EXPECT_EQ(a.observations[i].u_px, b.observations[i].u_px);
  config.led_half_angle_deg = 95.0;
  EXPECT_THROW((void)simulate_tracker_flight(config, 3), ConfigError);
}

TEST(TrackerFaults, GiveTheThesisTrackersFigures) {
  const TrackerFlight& f = flight();
  const std::vector<FaultyObservation> faulty =
      apply_tracker_faults(f.observations, f.model, TrackerFaultsConfig{}, 11);
  auto counts = count(faulty);
  const auto n = static_cast<double>(faulty.size());
  EXPECT_NEAR(counts[ObservationFault::kStale] / n, 0.058, 0.015);
  EXPECT_NEAR(counts[ObservationFault::kJump] / n, 0.019, 0.005);
  EXPECT_NEAR(counts[ObservationFault::kSwapped] / n, 0.005, 0.003);
  // Big jumps: 0.09 per LED-second, a median of 4 rows each.
  const double led_seconds = n * 0.01;
  EXPECT_NEAR(counts[ObservationFault::kBigJump] / led_seconds, 0.09 * 4.5, 0.2);
  // Stale values repeat the row before's exactly; everything stays on the sensor.
  std::map<int, const FaultyObservation*> previous;
  std::int64_t row_us = -1;
  std::int64_t previous_row_us = -1;
  std::size_t repeats = 0;
  for (const FaultyObservation& o : faulty) {
    if (o.observation.t_us != row_us) {
      previous_row_us = row_us;
      row_us = o.observation.t_us;
    }
    const auto before = previous.find(o.observation.marker);
    if (o.fault == ObservationFault::kStale) {
      ASSERT_NE(before, previous.end());
      EXPECT_EQ(before->second->observation.t_us, previous_row_us);
      EXPECT_EQ(before->second->observation.u_px, o.observation.u_px);
      EXPECT_EQ(before->second->observation.v_px, o.observation.v_px);
      ++repeats;
    }
    EXPECT_GE(o.observation.u_px, 0.0);
    EXPECT_LE(o.observation.u_px, 127.0);
    previous[o.observation.marker] = &o;
  }
  EXPECT_EQ(static_cast<double>(repeats), counts[ObservationFault::kStale]);
  // Gaps beyond the geometry's, and rows with one LED fewer.
  EXPECT_LT(n, 0.97 * static_cast<double>(f.observations.size()));
  EXPECT_GT(n, 0.75 * static_cast<double>(f.observations.size()));
}

TEST(TrackerFaults, TheNoiseIsTheSameWithAndWithoutTheFaults) {
  const TrackerFlight& f = flight();
  TrackerFaultsConfig noise_only;
  noise_only.stale_share = noise_only.swap_share = noise_only.jump_share = 0.0;
  noise_only.big_jump_rate_per_led_s = noise_only.missing_led_row_share = 0.0;
  noise_only.gap_rate_per_s = noise_only.relock_wrong_probability = 0.0;
  const auto noisy = apply_tracker_faults(f.observations, f.model, noise_only, 5);
  const auto faulty = apply_tracker_faults(f.observations, f.model, TrackerFaultsConfig{}, 5);
  ASSERT_EQ(noisy.size(), f.observations.size());
  std::map<std::pair<std::int64_t, int>, const FaultyObservation*> by_key;
  for (const FaultyObservation& o : noisy) by_key[{o.observation.t_us, o.observation.marker}] = &o;
  std::size_t same = 0;
  std::size_t clean = 0;
  for (const FaultyObservation& o : faulty) {
    if (o.fault != ObservationFault::kNone) continue;
    ++clean;
    const FaultyObservation* twin = by_key.at({o.observation.t_us, o.observation.marker});
    same += twin->observation.u_px == o.observation.u_px ? 1 : 0;
  }
  EXPECT_EQ(same, clean);
  // The noise: 0.6 px white and about 0.7 px of bias.
  double sum2 = 0.0;
  for (std::size_t i = 0; i < noisy.size(); ++i)
    sum2 += std::pow(noisy[i].observation.u_px - f.observations[i].u_px, 2);
  EXPECT_NEAR(std::sqrt(sum2 / static_cast<double>(noisy.size())), std::hypot(0.6, 0.5), 0.15);
}

TEST(TrackerFaults, RefuseObservationsOutOfTimeOrderAndBadSettings) {
  const TrackerFlight& f = flight();
  std::vector<MarkerObservation> reversed(f.observations.begin(), f.observations.begin() + 100);
  std::reverse(reversed.begin(), reversed.end());
  EXPECT_THROW((void)apply_tracker_faults(reversed, f.model, TrackerFaultsConfig{}, 1),
               ConfigError);
  TrackerFaultsConfig bad;
  bad.stale_share = 1.5;
  EXPECT_THROW((void)apply_tracker_faults(f.observations, f.model, bad, 1), ConfigError);
}

}  // namespace
}  // namespace evmocap::sim
