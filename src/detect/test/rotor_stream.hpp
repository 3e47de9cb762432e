#pragma once

// A second generator of marker-less drone streams, unlike the simulator's (which renders a lit
// scene and a pixel model): drones drawn straight into events, each a hub and four rotor discs
// of its own size, blade count and speed, flying straight lines across a 640 x 480 sensor;
// every pixel a blade passes fires (or, a tenth of them, does not) with its own latency; the
// hubs' moving edges, a large shadow sweeping the floor, and noise events at 2 Hz a pixel.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/core/image_box.hpp>
#include <map>
#include <numbers>
#include <random>
#include <vector>

namespace evmocap::detect::test {

struct RotorStream {
  std::vector<Event> events;
  std::map<std::int64_t, std::vector<ImageBox>> boxes;  ///< every 20 ms
  SensorGeometry sensor{640, 480};
};

struct StreamDrone {
  double x_px, y_px, vx_px_s, vy_px_s;
  double arm_px;    ///< centre to rotor axis
  double rotor_px;  ///< rotor disc radius
  int blades;
  double revolutions_hz;
  double phase_rad;
};

inline RotorStream rotor_stream(std::uint64_t seed, int drones, double duration_s) {
  RotorStream s;
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<StreamDrone> fleet;
  for (int i = 0; i < drones; ++i) {
    StreamDrone d;
    d.rotor_px = 4.0 + 10.0 * uniform(random);
    d.arm_px = d.rotor_px * (1.45 + 0.6 * uniform(random));  // discs about touching, or apart
    // Spread over the sensor in a grid so that boxes do not overlap at the start.
    d.x_px = 80.0 + 480.0 * ((i % 3) + 0.5) / 3.0 + 30.0 * (uniform(random) - 0.5);
    d.y_px = 60.0 + 360.0 * ((i / 3) % 2 + 0.5) / 2.0 + 30.0 * (uniform(random) - 0.5);
    const double speed = 20.0 + 60.0 * uniform(random);
    const double heading = 2.0 * std::numbers::pi * uniform(random);
    d.vx_px_s = speed * std::cos(heading);
    d.vy_px_s = speed * std::sin(heading);
    d.blades = 2 + static_cast<int>(random() % 2);
    d.revolutions_hz = 80.0 + 220.0 * uniform(random);
    d.phase_rad = 2.0 * std::numbers::pi * uniform(random);
    fleet.push_back(d);
  }
  std::vector<std::uint8_t> covered(static_cast<std::size_t>(s.sensor.width) * s.sensor.height, 0);
  std::vector<float> latency_us(covered.size());
  std::vector<std::uint8_t> dead(covered.size());
  for (std::size_t p = 0; p < covered.size(); ++p) {
    latency_us[p] = static_cast<float>(100.0 * uniform(random));
    dead[p] = uniform(random) < 0.1;
  }
  std::vector<std::uint8_t> now(covered.size(), 0);
  std::vector<std::size_t> now_list;      // the pixels covered this step
  std::vector<std::size_t> covered_list;  // and the step before
  const auto cover = [&](int x, int y) {
    const std::size_t p =
        static_cast<std::size_t>(y) * s.sensor.width + static_cast<std::size_t>(x);
    if (!now[p]) now_list.push_back(p);
    now[p] = 1;
  };
  constexpr double kStep_s = 50e-6;
  const double blade_width = 0.25;  // of the angle between blades
  for (double t = 0.0; t < duration_s; t += kStep_s) {
    now_list.clear();
    for (const StreamDrone& d : fleet) {
      const double cx = d.x_px + d.vx_px_s * t;
      const double cy = d.y_px + d.vy_px_s * t;
      const double spin = d.phase_rad + 2.0 * std::numbers::pi * d.revolutions_hz * t;
      const double sector = 2.0 * std::numbers::pi / d.blades;
      // The hub: a dark square between the rotors.
      const double hub = 0.45 * d.arm_px;
      for (int y = static_cast<int>(cy - hub); y <= static_cast<int>(cy + hub); ++y)
        for (int x = static_cast<int>(cx - hub); x <= static_cast<int>(cx + hub); ++x)
          if (x >= 0 && y >= 0 && x < s.sensor.width && y < s.sensor.height) cover(x, y);
      for (int r = 0; r < 4; ++r) {
        const double a = std::numbers::pi / 4.0 + r * std::numbers::pi / 2.0;
        const double rx = cx + d.arm_px * std::cos(a);
        const double ry = cy + d.arm_px * std::sin(a);
        const double direction = r % 2 == 0 ? 1.0 : -1.0;  // neighbours turn opposite ways
        for (int y = static_cast<int>(ry - d.rotor_px); y <= static_cast<int>(ry + d.rotor_px); ++y)
          for (int x = static_cast<int>(rx - d.rotor_px); x <= static_cast<int>(rx + d.rotor_px);
               ++x) {
            if (x < 0 || y < 0 || x >= s.sensor.width || y >= s.sensor.height) continue;
            const double dx = x - rx;
            const double dy = y - ry;
            if (dx * dx + dy * dy > d.rotor_px * d.rotor_px || dx * dx + dy * dy < 2.0) continue;
            const double angle =
                std::fmod(direction * spin - std::atan2(dy, dx) + 64.0 * std::numbers::pi, sector);
            if (angle < blade_width * sector) cover(x, y);
          }
      }
    }
    // A shadow's edge sweeping the floor at 150 px/s: a column of events.
    const int shadow = static_cast<int>(std::fmod(150.0 * t, s.sensor.width));
    for (int y = 0; y < s.sensor.height; y += 1) cover(shadow, y);
    const auto t_us = static_cast<std::int64_t>(std::llround(t * 1e6));
    const auto fire = [&](std::size_t p, std::uint8_t polarity) {
      if (dead[p]) return;
      s.events.push_back({t_us + static_cast<std::int64_t>(latency_us[p]),
                          static_cast<std::uint16_t>(p % s.sensor.width),
                          static_cast<std::uint16_t>(p / s.sensor.width), polarity});
    };
    for (const std::size_t p : now_list)  // newly covered: a dark blade or hub arrives
      if (!covered[p]) fire(p, kOff);
    for (const std::size_t p : covered_list)  // uncovered: the floor shows again
      if (!now[p]) fire(p, kOn);
    for (const std::size_t p : covered_list) covered[p] = 0;
    for (const std::size_t p : now_list) covered[p] = 1;
    covered_list.swap(now_list);
    for (const std::size_t p : covered_list) now[p] = 0;
    // Noise, 2 Hz a pixel.
    const double noise_events = 2.0 * static_cast<double>(now.size()) * kStep_s;
    for (int k = 0; k < static_cast<int>(noise_events + uniform(random)); ++k)
      s.events.push_back({t_us + static_cast<std::int64_t>(50.0 * uniform(random)),
                          static_cast<std::uint16_t>(random() % s.sensor.width),
                          static_cast<std::uint16_t>(random() % s.sensor.height),
                          static_cast<std::uint8_t>(random() % 2)});
    if (t_us % 20000 == 0) {
      std::vector<ImageBox>& list = s.boxes[t_us];
      for (const StreamDrone& d : fleet) {
        const double reach = d.arm_px * std::numbers::sqrt2 / 2.0 + d.rotor_px;
        ImageBox b{d.x_px + d.vx_px_s * t - reach, d.y_px + d.vy_px_s * t - reach,
                   d.x_px + d.vx_px_s * t + reach, d.y_px + d.vy_px_s * t + reach};
        b.x_min_px = std::max(0.0, b.x_min_px);
        b.y_min_px = std::max(0.0, b.y_min_px);
        b.x_max_px = std::min<double>(s.sensor.width, b.x_max_px);
        b.y_max_px = std::min<double>(s.sensor.height, b.y_max_px);
        if (b.x_max_px - b.x_min_px > 4.0 && b.y_max_px - b.y_min_px > 4.0) list.push_back(b);
      }
    }
  }
  std::stable_sort(s.events.begin(), s.events.end(),
                   [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  return s;
}

}  // namespace evmocap::detect::test
