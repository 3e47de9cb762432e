#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/markers/transitions.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "../src/scene.hpp"

namespace evmocap::sim {
namespace {

Scenario from_yaml(const std::string& text) {
  return parse_scenario(text, "test.yaml", ".");
}

/// A DVS128 looking up at the ceiling; `bodies` and extra top-level keys appended.
std::string base_yaml(const std::string& extra, const std::string& sensor_extra = "") {
  return "seed: 3\nduration_s: 1.0\nsensor:\n  preset: dvs128\n  pose: {position_m: [0, 0, 0], "
         "look_at_m: [0, 0, 1], up: [0, 1, 0]}\n" +
         sensor_extra + "background: {plane_z_m: 3.0, texture: uniform, albedo: 0.5}\n" + extra;
}

struct Recorder final : GroundTruthSink {
  struct Led {
    double t_s;
    std::size_t body;
    int id;
    Eigen::Vector2d pixel;
    bool visible;
  };
  std::vector<Led> leds;
  std::vector<std::pair<double, RigidTransform>> camera_poses;
  std::vector<BoxTruth> boxes;
  void on_pose(double t_s, std::size_t, const RigidTransform&,
               const RigidTransform& camera_from_body) override {
    camera_poses.emplace_back(t_s, camera_from_body);
  }
  void on_led(double t_s, std::size_t body, int id, const Eigen::Vector2d& pixel,
              bool visible) override {
    leds.push_back({t_s, body, id, pixel, visible});
  }
  void on_box(double, std::size_t, const BoxTruth& box) override { boxes.push_back(box); }
};

std::vector<Event> run(Simulator& simulator, GroundTruthSink* truth = nullptr) {
  std::vector<Event> events;
  simulator.run([&](EventSpan batch) { events.insert(events.end(), batch.begin(), batch.end()); },
                truth);
  return events;
}

TEST(Simulator, EventsAreTimeOrderedAndOnTheSensor) {
  Simulator simulator(from_yaml(base_yaml(
      "bodies:\n  - name: q\n    leds: [{id: 0, position_m: [0.1, 0, 0], frequency_hz: 900}]\n"
      "    motion: {type: circle, centre_m: [0, 0, 1], radius_m: 0.2, period_s: 1.0}\n")));
  const std::vector<Event> events = run(simulator);
  ASSERT_GT(events.size(), 1000u);
  for (std::size_t i = 1; i < events.size(); ++i) ASSERT_LE(events[i - 1].t_us, events[i].t_us);
  for (const Event& e : events) ASSERT_TRUE(simulator.geometry().contains(e.x, e.y));
  EXPECT_EQ(simulator.stats().events, events.size());
}

TEST(Simulator, SameSeedSameEventsOtherSeedOthers) {
  const std::string yaml = base_yaml(
      "bodies:\n  - name: q\n    leds: [{id: 0, position_m: [0.1, 0, 0], frequency_hz: 900}]\n"
      "    motion: {type: hover, position_m: [0, 0, 1], drift_m: 0.05}\n");
  Scenario first = from_yaml(yaml);
  first.duration_s = 0.4;
  Simulator a(first);
  Simulator b(first);
  Scenario other = first;
  other.seed = 4;
  Simulator c(std::move(other));
  const auto events_a = run(a);
  const auto events_b = run(b);
  const auto events_c = run(c);
  ASSERT_EQ(events_a.size(), events_b.size());
  EXPECT_TRUE(events_a == events_b);
  EXPECT_FALSE(events_a == events_c);
}

TEST(Simulator, NoiseRatesMatchTheConfiguration) {
  // A static, evenly lit scene: every event is noise.
  const double leak_hz = 2.0;
  const double shot_hz = 1.5;
  const double hot_hz = 400.0;
  Scenario s =
      from_yaml(base_yaml("lighting: {ambient_lux: 200}\nbodies: []\n",
                          "  noise: {leak_hz: 2.0, shot_hz: 1.5, shot_reference_lux: 100, "
                          "hot_pixels: 5, hot_pixel_hz: 400}\n  pixel: {dark_lux: 0.001}\n"));
  s.duration_s = 4.0;
  Simulator simulator(std::move(s));
  const auto events = run(simulator);
  EXPECT_EQ(simulator.stats().signal_events, 0u);
  const double pixels = 128.0 * 128.0;
  // Background lux = 0.5 * 200 = the shot reference, so shot noise runs at shot_hz.
  const double expected = 4.0 * (pixels * (leak_hz + shot_hz) + 5 * hot_hz);
  EXPECT_NEAR(static_cast<double>(events.size()), expected, 0.05 * expected);
  std::size_t on = 0;
  for (const Event& e : events) on += e.polarity == kOn;
  // Leak is all ON, shot and hot pixels half ON.
  const double expected_on = 4.0 * (pixels * (leak_hz + shot_hz / 2) + 5 * hot_hz / 2);
  EXPECT_NEAR(static_cast<double>(on), expected_on, 0.05 * expected_on);
}

/// A board of LEDs facing the camera, still, 1 m away.
std::string led_board(const std::vector<double>& frequencies_hz) {
  std::string leds;
  for (std::size_t i = 0; i < frequencies_hz.size(); ++i)
    leds += "      - {id: " + std::to_string(i) + ", position_m: [" +
            std::to_string(0.1 * (static_cast<double>(i % 2) * 2 - 1)) + ", " +
            std::to_string(0.1 * (static_cast<double>(i / 2) * 2 - 1)) +
            ", -0.02], frequency_hz: " + std::to_string(frequencies_hz[i]) + "}\n";
  return "bodies:\n  - name: board\n    frame: none\n    leds:\n" + leds +
         "    motion: {type: hover, position_m: [0, 0, 1], drift_m: 0, tilt: false}\n";
}

TEST(Simulator, LedTransitionIntervalsPeakAtThePeriod) {
  const std::vector<double> frequencies = {740.0, 1030.0, 1320.0, 1610.0};
  Simulator simulator(from_yaml(base_yaml(led_board(frequencies))));
  Recorder truth;
  const auto events = run(simulator, &truth);
  // Per LED: histogram (1 us bins) of same-type transition intervals on pixels near its image.
  std::map<int, std::map<std::int64_t, int>> histograms;
  std::map<int, Eigen::Vector2d> where;
  for (const auto& led : truth.leds) where[led.id] = led.pixel;
  markers::TransitionDetector detector(simulator.geometry());
  detector.add(events, [&](const markers::Transition& t) {
    if (t.interval_us == 0) return;
    for (const auto& [id, pixel] : where)
      if ((Eigen::Vector2d(t.x, t.y) - pixel).norm() < 2.0) ++histograms[id][t.interval_us];
  });
  for (std::size_t id = 0; id < frequencies.size(); ++id) {
    const auto& histogram = histograms[static_cast<int>(id)];
    ASSERT_FALSE(histogram.empty()) << "LED " << id;
    const auto peak =
        std::max_element(histogram.begin(), histogram.end(),
                         [](const auto& a, const auto& b) { return a.second < b.second; });
    const double period_us = 1e6 / frequencies[id];
    if (std::getenv("EVMOCAP_DEBUG"))
      for (const auto& [interval, count] : histogram)
        if (count > 5)
          std::printf("led %zu interval %lld count %d\n", id, static_cast<long long>(interval),
                      count);
    EXPECT_NEAR(static_cast<double>(peak->first), period_us, 0.01 * period_us)
        << "LED at " << frequencies[id] << " Hz";
  }
}

TEST(Simulator, LedGroundTruthIsTheCameraProjectionAndEventsSitOnIt) {
  Scenario s = from_yaml(base_yaml(
      "bodies:\n  - name: q\n    leds:\n      - {id: 4, position_m: [0.15, 0.05, -0.02], "
      "frequency_hz: 1000}\n    motion: {type: circle, centre_m: [0.1, 0, 1.2], radius_m: 0.3, "
      "period_s: 2.0}\n"));
  s.ground_truth.led_rate_hz = 2000.0;
  Simulator simulator(std::move(s));
  Recorder truth;
  const auto events = run(simulator, &truth);
  ASSERT_EQ(truth.leds.size(), 2000u);  // 1 s at 2 kHz
  const CameraModel& camera = simulator.camera();
  const RigidTransform camera_from_world = simulator.scenario().sensor.world_from_camera.inverse();
  const Eigen::Vector3d led(0.15, 0.05, -0.02);
  for (const auto& record : truth.leds) {
    const RigidTransform world_from_body =
        simulator.scenario().bodies[0].motion->pose_at(record.t_s);
    const auto expected = camera.project(camera_from_world * (world_from_body * led));
    ASSERT_TRUE(expected);
    EXPECT_NEAR((record.pixel - *expected).norm(), 0.0, 1e-9);
    EXPECT_TRUE(record.visible);
  }
  // The events near the LED's image over 2 ms centre on the ground truth to a fraction of a
  // pixel.
  for (const double t_s : {0.2, 0.5, 0.8}) {
    const auto& record = truth.leds[static_cast<std::size_t>(t_s * 2000.0)];
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int count = 0;
    for (const Event& e : events) {
      const double t = static_cast<double>(e.t_us) * 1e-6;
      if (t < t_s - 0.001 || t > t_s + 0.001) continue;
      const Eigen::Vector2d p(e.x, e.y);
      if ((p - record.pixel).norm() > 3.0) continue;
      sum += p;
      ++count;
    }
    ASSERT_GT(count, 10);
    EXPECT_LT((sum / count - record.pixel).norm(), 0.5) << "t = " << t_s;
  }
}

TEST(Simulator, LedsTurnedAwayOrHiddenAreNotVisible) {
  // Body 'low' hovers between the camera and body 'high'; 'high' flips, so its LED faces away
  // for part of each flip.
  Scenario s = from_yaml(base_yaml(
      "bodies:\n"
      "  - name: high\n    leds: [{id: 0, position_m: [0, 0, -0.02], frequency_hz: 1000, "
      "half_angle_deg: 40}]\n    motion: {type: hover, position_m: [0.3, 0, 1.5], drift_m: 0, "
      "flips: {first_s: 0.2, count: 1, duration_s: 0.5, drop_m: 0}}\n"
      "  - name: low\n    frame: {hub_radius_m: 0.08}\n    motion: {type: hover, position_m: [0, "
      "0, 0.75], drift_m: 0}\n"
      "  - name: hidden\n    leds: [{id: 0, position_m: [0, 0, -0.02], frequency_hz: 1200}]\n"
      "    motion: {type: hover, position_m: [0, 0, 1.5], drift_m: 0}\n"));
  Simulator simulator(std::move(s));
  Recorder truth;
  (void)run(simulator, &truth);
  int high_visible = 0;
  int high_hidden = 0;
  for (const auto& led : truth.leds) {
    if (led.body == 2) {
      EXPECT_FALSE(led.visible) << "behind the hub of 'low' at " << led.t_s;
    }
    if (led.body != 0) continue;
    const bool in_flip = led.t_s > 0.2 && led.t_s < 0.7;
    if (!in_flip) {
      EXPECT_TRUE(led.visible) << led.t_s;
    }
    (led.visible ? high_visible : high_hidden) += 1;
  }
  EXPECT_GT(high_hidden, 150);  // much of the 0.5 s flip
  EXPECT_GT(high_visible, 400);
}

TEST(Simulator, ReadoutLimitDelaysThenDropsAndCounts) {
  Scenario s = from_yaml(base_yaml(
      "lighting: {ambient_lux: 300, strobe_rate_hz: 100, strobe_duration_us: 200, strobe_lux: "
      "30000}\nbodies: []\n",
      "  readout: {max_rate_eps: 200000, max_delay_us: 2000}\n"));
  s.duration_s = 0.1;
  Simulator simulator(std::move(s));
  const auto events = run(simulator);
  const SimulationStats& stats = simulator.stats();
  EXPECT_GT(stats.dropped_events, 0u);
  EXPECT_LE(stats.max_readout_delay_us, 2000.0 + 1e-6);
  EXPECT_EQ(stats.events + stats.dropped_events, stats.signal_events + stats.noise_events);
  // Never faster than the limit: any 1 ms holds at most 200 events (+1 for the edges).
  std::size_t first = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    while (events[i].t_us - events[first].t_us >= 1000) ++first;
    ASSERT_LE(i - first + 1, 201u);
  }
}

TEST(Simulator, PropellersMakeEventsAtTheBladePassRate) {
  Scenario s = from_yaml(base_yaml(
      "bodies:\n  - name: q\n    frame: {rotor_hz: 80, blades: 2}\n    motion: {type: hover, "
      "position_m: [0, 0, 1], drift_m: 0, tilt: false}\n"));
  Simulator simulator(std::move(s));
  const auto events = run(simulator);
  markers::TransitionDetector detector(simulator.geometry());
  markers::FrequencyHistogram histogram(10.0, 1000.0);
  detector.add(events, [&](const markers::Transition& t) { histogram.add(t); });
  const auto& counts = histogram.counts();
  const auto peak =
      static_cast<std::size_t>(std::max_element(counts.begin(), counts.end()) - counts.begin());
  EXPECT_NEAR(histogram.centre_hz(peak), 160.0, 10.0);  // 80 Hz x 2 blades
}

TEST(Simulator, AHexacoptersSixRotorsEachMakeEvents) {
  // Arms at 30, 90, ... 330 degrees; between two rotors (at 0, 60, ... degrees) there is none.
  Scenario s = from_yaml(base_yaml(
      "bodies:\n  - name: h\n    frame: {rotors: 6, arm_length_m: 0.12, propeller_radius_m: "
      "0.04, hub_radius_m: 0.03, rotor_hz: 90}\n    motion: {type: hover, position_m: [0, 0, "
      "1], drift_m: 0, tilt: false}\n"));
  s.duration_s = 0.2;
  Simulator simulator(std::move(s));
  Recorder truth;
  const auto events = run(simulator, &truth);
  ASSERT_FALSE(truth.camera_poses.empty());
  const RigidTransform& camera_from_body = truth.camera_poses.front().second;
  // Events within a ring from a point 12 cm out at this angle (a rotor's motor hides its hub).
  const auto events_near = [&](double angle_deg, double from_px, double to_px) {
    const double a = angle_deg * std::numbers::pi / 180.0;
    const auto centre = simulator.camera().project(
        camera_from_body * Eigen::Vector3d(0.12 * std::cos(a), 0.12 * std::sin(a), 0.015));
    EXPECT_TRUE(centre.has_value());
    if (!centre) return std::size_t{0};
    return static_cast<std::size_t>(
        std::count_if(events.begin(), events.end(), [&](const Event& e) {
          const double distance = std::hypot(e.x - centre->x(), e.y - centre->y());
          return distance >= from_px && distance < to_px;
        }));
  };
  for (int k = 0; k < 6; ++k) {
    const std::size_t on_rotor = events_near(30.0 + 60.0 * k, 2.5, 4.5);
    const std::size_t between = events_near(60.0 * k, 0.0, 2.0);
    EXPECT_GT(on_rotor, 200u) << "rotor " << k;
    EXPECT_LT(between, on_rotor / 10) << "rotor " << k;
  }
  EXPECT_THROW((void)from_yaml(base_yaml("bodies:\n  - name: h\n    frame: {rotors: 5}\n    "
                                         "motion: {type: hover, position_m: [0, 0, 1]}\n")),
               ConfigError);
}

TEST(Simulator, ABlobsFloorHasTwoReflectancesWithHardEdges) {
  BackgroundConfig blobs;
  blobs.texture = "blobs";
  blobs.albedo = 0.5;
  blobs.contrast = 0.4;
  blobs.tile_m = 0.2;
  std::map<long, int> values;
  int edges = 0;
  double previous = -1.0;
  for (int i = 0; i < 4000; ++i) {
    const double albedo = detail::texture_albedo(blobs, 0.001 * i, 0.37, 5);
    ++values[std::lround(albedo * 1000.0)];
    edges += previous >= 0.0 && albedo != previous;
    previous = albedo;
  }
  ASSERT_EQ(values.size(), 2u);  // 0.3 and 0.7, nothing in between
  EXPECT_EQ(values.begin()->first, 300);
  EXPECT_EQ(values.rbegin()->first, 700);
  EXPECT_GT(edges, 4);  // 4 m of floor crosses several patches
}

TEST(Simulator, BoxesContainTheLeds) {
  Scenario s = from_yaml(base_yaml(
      "bodies:\n  - name: q\n    leds: [{id: 0, position_m: [0.07, 0.07, -0.02], frequency_hz: "
      "800}]\n    motion: {type: figure8, centre_m: [0, 0, 1], size_m: 0.5, period_s: 1}\n"));
  s.ground_truth.box_rate_hz = 1000.0;
  s.ground_truth.led_rate_hz = 1000.0;
  Simulator simulator(std::move(s));
  Recorder truth;
  (void)run(simulator, &truth);
  ASSERT_EQ(truth.boxes.size(), truth.leds.size());
  for (std::size_t i = 0; i < truth.boxes.size(); ++i) {
    const BoxTruth& box = truth.boxes[i];
    ASSERT_TRUE(box.in_image);
    EXPECT_GT(box.visible_fraction, 0.9);
    const Eigen::Vector2d& p = truth.leds[i].pixel;
    EXPECT_TRUE(p.x() >= box.x_min_px && p.x() <= box.x_max_px && p.y() >= box.y_min_px &&
                p.y() <= box.y_max_px)
        << "LED " << p.transpose() << " box " << box.x_min_px << " " << box.y_min_px << " "
        << box.x_max_px << " " << box.y_max_px;
  }
}

TEST(Simulator, MainsFlickerMakesEveryPixelBlinkAtItsFrequency) {
  Scenario s = from_yaml(base_yaml(
      "render_rate_hz: 500\nlighting: {ambient_lux: 400, flicker_hz: 100, flicker_depth: 0.5}\n"
      "bodies: []\n",
      "  noise: {leak_hz: 0, shot_hz: 0}\n"));
  s.duration_s = 0.15;
  Simulator simulator(std::move(s));
  const auto events = run(simulator);
  markers::TransitionDetector detector(simulator.geometry());
  markers::FrequencyHistogram histogram(5.0, 1000.0);
  std::vector<bool> seen(128 * 128, false);
  for (const Event& e : events) seen[static_cast<std::size_t>(e.y) * 128 + e.x] = true;
  detector.add(events, [&](const markers::Transition& t) { histogram.add(t); });
  const auto& counts = histogram.counts();
  const auto peak =
      static_cast<std::size_t>(std::max_element(counts.begin(), counts.end()) - counts.begin());
  EXPECT_NEAR(histogram.centre_hz(peak), 100.0, 5.0);
  EXPECT_GT(std::count(seen.begin(), seen.end(), true), 128 * 128 * 95 / 100);
}

TEST(Simulator, ACameraOnACarrierSeesAStillLedMove) {
  // The camera circles under a still LED: the LED's image moves, and the ground truth in the
  // camera frame follows the carrier.
  Scenario s = from_yaml(base_yaml(
      "bodies:\n  - name: beacon\n    frame: none\n    leds: [{id: 0, position_m: [0, 0, 0], "
      "frequency_hz: 1000}]\n    motion: {type: hover, position_m: [0, 0, 1.2], drift_m: 0, tilt: "
      "false}\n",
      "  carrier: {type: circle, centre_m: [0, 0, 0], radius_m: 0.2, period_s: 1.0, tilt: "
      "false}\n"));
  s.render_rate_hz = 250.0;  // a moving camera renders every pixel: keep the test quick
  s.duration_s = 0.6;
  Simulator simulator(std::move(s));
  Recorder truth;
  (void)run(simulator, &truth);
  double u_min = 1e9;
  double u_max = -1e9;
  for (const auto& led : truth.leds) {
    u_min = std::min(u_min, led.pixel.x());
    u_max = std::max(u_max, led.pixel.x());
  }
  // 0.2 m at 1.2 m is about 19 px either way with a 112 px focal length.
  EXPECT_GT(u_max - u_min, 30.0);
  ASSERT_FALSE(truth.camera_poses.empty());
  const RigidTransform& first = truth.camera_poses.front().second;
  EXPECT_NEAR(first.translation().norm(), std::hypot(0.2, 1.2), 1e-6);
}

}  // namespace
}  // namespace evmocap::sim
