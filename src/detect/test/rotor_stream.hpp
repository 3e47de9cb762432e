#pragma once

// A second generator of marker-less drone streams, unlike the simulator's (which renders a lit
// scene and a pixel model): drones drawn straight into events, each a hub and four rotor discs
// of its own size, blade count and speed, flying straight lines across a 640 x 480 sensor;
// every pixel a blade passes fires (or, a tenth of them, does not) with its own latency; the
// hubs' moving edges, a large shadow sweeping the floor, and noise events at 2 Hz a pixel.
// Its harder streams (RotorStreamOptions) add hexacopters, two drones whose paths cross, a
// textured floor seen from a shaking camera, hot pixels blinking in the blade-pass band, and
// more noise.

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
  int rotors{4};
  double revolutions_hz;
  double phase_rad;
  double until_s{1e9};  ///< its rotors stop and it is gone from here on
};

struct RotorStreamOptions {
  int drones{5};
  double duration_s{0.6};
  double hexacopter_share{0.0};  ///< of the drones, six rotors at 60 degrees
  bool crossing{false};          ///< two more drones whose paths cross at mid-stream
  double shake_px{0.0};          ///< a textured floor and the camera shaking this much (7, 13 Hz)
  int hot_pixels{0};             ///< pixels blinking on their own at 150-1500 Hz
  double noise_hz{2.0};          ///< per pixel
  double min_speed_px_s{20.0};   ///< the drones' image speeds, drawn in this range
  double max_speed_px_s{80.0};
  std::vector<StreamDrone> given;  ///< drones as they are, after those drawn at random
};

inline RotorStream rotor_stream(std::uint64_t seed, const RotorStreamOptions& options) {
  RotorStream s;
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<StreamDrone> fleet;
  const int drones = options.drones;
  const double duration_s = options.duration_s;
  for (int i = 0; i < drones; ++i) {
    StreamDrone d;
    d.rotor_px = 4.0 + 10.0 * uniform(random);
    d.arm_px = d.rotor_px * (1.45 + 0.6 * uniform(random));  // discs about touching, or apart
    if (options.hexacopter_share > 0.0 && uniform(random) < options.hexacopter_share) {
      d.rotors = 6;  // neighbours 60 degrees apart: an arm of two radii or more keeps discs apart
      d.arm_px = d.rotor_px * (2.0 + 0.4 * uniform(random));
    }
    // Spread over the sensor in a grid so that boxes do not overlap at the start.
    d.x_px = 80.0 + 480.0 * ((i % 3) + 0.5) / 3.0 + 30.0 * (uniform(random) - 0.5);
    d.y_px = 60.0 + 360.0 * ((i / 3) % 2 + 0.5) / 2.0 + 30.0 * (uniform(random) - 0.5);
    const double speed = options.min_speed_px_s +
                         (options.max_speed_px_s - options.min_speed_px_s) * uniform(random);
    const double heading = 2.0 * std::numbers::pi * uniform(random);
    d.vx_px_s = speed * std::cos(heading);
    d.vy_px_s = speed * std::sin(heading);
    d.blades = 2 + static_cast<int>(random() % 2);
    d.revolutions_hz = 80.0 + 220.0 * uniform(random);
    d.phase_rad = 2.0 * std::numbers::pi * uniform(random);
    fleet.push_back(d);
  }
  if (options.crossing) {
    // Two more drones between the rows, flying at each other's paths: at 70 % of the stream
    // their centres pass 6-16 px apart, one over the other.
    const double meet_x = 200.0 + 240.0 * uniform(random);
    const double meet_y = 240.0 + 20.0 * (uniform(random) - 0.5);
    for (int k = 0; k < 2; ++k) {
      StreamDrone d;
      d.rotor_px = 6.0 + 6.0 * uniform(random);
      d.arm_px = d.rotor_px * (1.45 + 0.5 * uniform(random));
      const double speed = 80.0 + 40.0 * uniform(random);
      const double heading = (k == 0 ? 0.0 : std::numbers::pi) + 0.5 * (uniform(random) - 0.5);
      d.vx_px_s = speed * std::cos(heading);
      d.vy_px_s = speed * std::sin(heading);
      const double miss_px = (k == 0 ? 1.0 : -1.0) * (3.0 + 5.0 * uniform(random));
      d.x_px = meet_x - d.vx_px_s * 0.7 * duration_s;
      d.y_px = meet_y + miss_px - d.vy_px_s * 0.7 * duration_s;
      d.blades = 2 + static_cast<int>(random() % 2);
      d.revolutions_hz = 80.0 + 220.0 * uniform(random);
      d.phase_rad = 2.0 * std::numbers::pi * uniform(random);
      fleet.push_back(d);
    }
  }
  fleet.insert(fleet.end(), options.given.begin(), options.given.end());
  // The camera's shake moves everything in the image; the floor is blobs of 8 px tiles.
  const auto shake = [&](double t) {
    const double w = 2.0 * std::numbers::pi;
    return std::pair<double, double>{
        options.shake_px * (0.6 * std::sin(w * 7.0 * t) + 0.4 * std::sin(w * 13.0 * t + 1.0)),
        options.shake_px * (0.6 * std::cos(w * 7.0 * t + 0.5) + 0.4 * std::sin(w * 11.0 * t))};
  };
  constexpr int kTile_px = 8;
  const int tiles_x = s.sensor.width / kTile_px + 8;
  const int tiles_y = s.sensor.height / kTile_px + 8;
  std::vector<float> tile(static_cast<std::size_t>(tiles_x) * static_cast<std::size_t>(tiles_y));
  if (options.shake_px > 0.0)
    for (float& v : tile) v = static_cast<float>(uniform(random));
  const auto floor_dark = [&](double x, double y) {  // bilinear over the tiles, then a threshold
    const double u = x / kTile_px + 4.0;
    const double v = y / kTile_px + 4.0;
    const int i = std::clamp(static_cast<int>(u), 0, tiles_x - 2);
    const int j = std::clamp(static_cast<int>(v), 0, tiles_y - 2);
    const double fu = u - i;
    const double fv = v - j;
    const auto at = [&](int a, int b) { return tile[static_cast<std::size_t>(b * tiles_x + a)]; };
    const double value = (1 - fu) * (1 - fv) * at(i, j) + fu * (1 - fv) * at(i + 1, j) +
                         (1 - fu) * fv * at(i, j + 1) + fu * fv * at(i + 1, j + 1);
    return value < 0.5;
  };
  struct HotPixel {
    std::size_t pixel;
    double period_s;
    double next_s;
    bool on;
  };
  std::vector<HotPixel> hot;
  for (int k = 0; k < options.hot_pixels; ++k) {
    const double rate_hz = 150.0 * std::pow(10.0, uniform(random));
    hot.push_back({static_cast<std::size_t>(random() % (s.sensor.width * s.sensor.height)),
                   1.0 / rate_hz, uniform(random) / rate_hz, false});
  }
  std::vector<std::uint8_t> floor_state;
  // The pixels whose floor can turn from light to dark under the shake: those whose tile corners
  // within the shake's reach are on both sides of the threshold (the bilinear value is a convex
  // mix of them). Only they are looked at every millisecond.
  std::vector<std::size_t> floor_edge_pixels;
  if (options.shake_px > 0.0) {
    floor_state.resize(static_cast<std::size_t>(s.sensor.width) * s.sensor.height);
    const auto [sx, sy] = shake(0.0);
    const auto tile_index = [&](double px, int tiles) {
      return std::clamp(static_cast<int>(px / kTile_px + 4.0), 0, tiles - 2);
    };
    for (std::size_t p = 0; p < floor_state.size(); ++p) {
      const auto x = static_cast<double>(p % s.sensor.width);
      const auto y = static_cast<double>(p / s.sensor.width);
      floor_state[p] = floor_dark(x + sx, y + sy);
      bool dark_corner = false;
      bool light_corner = false;
      for (int j = tile_index(y - options.shake_px, tiles_y);
           j <= tile_index(y + options.shake_px, tiles_y) + 1; ++j)
        for (int i = tile_index(x - options.shake_px, tiles_x);
             i <= tile_index(x + options.shake_px, tiles_x) + 1; ++i)
          (tile[static_cast<std::size_t>(j * tiles_x + i)] < 0.5 ? dark_corner : light_corner) =
              true;
      if (dark_corner && light_corner) floor_edge_pixels.push_back(p);
    }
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
  for (double t = 0.0; t < duration_s; t += kStep_s) {
    now_list.clear();
    const auto [shake_x, shake_y] = shake(t);
    for (const StreamDrone& d : fleet) {
      if (t >= d.until_s) continue;
      const double cx = d.x_px + d.vx_px_s * t + shake_x;
      const double cy = d.y_px + d.vy_px_s * t + shake_y;
      const double spin = d.phase_rad + 2.0 * std::numbers::pi * d.revolutions_hz * t;
      // The hub: a dark square between the rotors.
      const double hub = 0.45 * d.arm_px;
      for (int y = static_cast<int>(cy - hub); y <= static_cast<int>(cy + hub); ++y)
        for (int x = static_cast<int>(cx - hub); x <= static_cast<int>(cx + hub); ++x)
          if (x >= 0 && y >= 0 && x < s.sensor.width && y < s.sensor.height) cover(x, y);
      for (int r = 0; r < d.rotors; ++r) {
        const double a = d.rotors == 4 ? std::numbers::pi / 4.0 + r * std::numbers::pi / 2.0
                                       : r * std::numbers::pi / 3.0;
        const double rx = cx + d.arm_px * std::cos(a);
        const double ry = cy + d.arm_px * std::sin(a);
        const double direction = r % 2 == 0 ? 1.0 : -1.0;  // neighbours turn opposite ways
        // A blade covers a quarter of the angle between blades. A pixel at angle phi is on one
        // where (direction * spin - phi) mod (2 pi / blades), times blades, is below pi / 2: where
        // e^{i blades direction spin} conj(dx + i dy)^blades lies in the first quadrant. No atan2
        // or fmod per pixel; they were most of this generator's time.
        const double turn = static_cast<double>(d.blades) * direction * spin;
        const double turn_re = std::cos(turn);
        const double turn_im = std::sin(turn);
        for (int y = static_cast<int>(ry - d.rotor_px); y <= static_cast<int>(ry + d.rotor_px); ++y)
          for (int x = static_cast<int>(rx - d.rotor_px); x <= static_cast<int>(rx + d.rotor_px);
               ++x) {
            if (x < 0 || y < 0 || x >= s.sensor.width || y >= s.sensor.height) continue;
            const double dx = x - rx;
            const double dy = y - ry;
            if (dx * dx + dy * dy > d.rotor_px * d.rotor_px || dx * dx + dy * dy < 2.0) continue;
            double power_re = dx;  // conj(dx + i dy)^blades
            double power_im = -dy;
            for (int k = 1; k < d.blades; ++k) {
              const double re = power_re * dx + power_im * dy;
              power_im = power_im * dx - power_re * dy;
              power_re = re;
            }
            const double blade_re = turn_re * power_re - turn_im * power_im;
            const double blade_im = turn_re * power_im + turn_im * power_re;
            if (blade_re > 0.0 && blade_im >= 0.0) cover(x, y);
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
    // The floor's edges, where the shaking camera moves them (every millisecond).
    if (options.shake_px > 0.0 && t_us % 1000 == 0) {
      for (const std::size_t p : floor_edge_pixels) {
        if (covered[p]) continue;
        const bool dark = floor_dark(static_cast<double>(p % s.sensor.width) + shake_x,
                                     static_cast<double>(p / s.sensor.width) + shake_y);
        if (dark != static_cast<bool>(floor_state[p])) {
          floor_state[p] = dark;
          fire(p, dark ? kOff : kOn);
        }
      }
    }
    for (HotPixel& h : hot)
      while (h.next_s <= t + kStep_s) {
        h.on = !h.on;
        s.events.push_back(
            {std::llround(h.next_s * 1e6), static_cast<std::uint16_t>(h.pixel % s.sensor.width),
             static_cast<std::uint16_t>(h.pixel / s.sensor.width), h.on ? kOn : kOff});
        h.next_s += 0.5 * h.period_s * (0.95 + 0.1 * uniform(random));
      }
    // Noise, a few events a second a pixel.
    const double noise_events = options.noise_hz * static_cast<double>(now.size()) * kStep_s;
    for (int k = 0; k < static_cast<int>(noise_events + uniform(random)); ++k)
      s.events.push_back({t_us + static_cast<std::int64_t>(50.0 * uniform(random)),
                          static_cast<std::uint16_t>(random() % s.sensor.width),
                          static_cast<std::uint16_t>(random() % s.sensor.height),
                          static_cast<std::uint8_t>(random() % 2)});
    if (t_us % 20000 == 0) {
      std::vector<ImageBox>& list = s.boxes[t_us];
      for (const StreamDrone& d : fleet) {
        if (t >= d.until_s) continue;
        // A quadrotor's rotors sit on the diagonals; a hexacopter's reach out along x.
        const double reach_x =
            (d.rotors == 4 ? d.arm_px * std::numbers::sqrt2 / 2.0 : d.arm_px) + d.rotor_px;
        const double reach_y =
            (d.rotors == 4 ? d.arm_px * std::numbers::sqrt2 / 2.0 : d.arm_px * std::sqrt(0.75)) +
            d.rotor_px;
        const double cx = d.x_px + d.vx_px_s * t + shake_x;
        const double cy = d.y_px + d.vy_px_s * t + shake_y;
        ImageBox b{cx - reach_x, cy - reach_y, cx + reach_x, cy + reach_y};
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

inline RotorStream rotor_stream(std::uint64_t seed, int drones, double duration_s) {
  RotorStreamOptions options;
  options.drones = drones;
  options.duration_s = duration_s;
  return rotor_stream(seed, options);
}

/// The harder streams: hexacopters, a crossing pair, a shaking camera over a textured floor,
/// hot pixels, and 5 Hz of noise a pixel.
inline RotorStreamOptions harder_rotor_stream(int drones, double duration_s) {
  RotorStreamOptions options;
  options.drones = drones;
  options.duration_s = duration_s;
  options.hexacopter_share = 0.3;
  options.crossing = true;
  options.shake_px = 3.0;
  options.hot_pixels = 40;
  options.noise_hz = 5.0;
  return options;
}

}  // namespace evmocap::detect::test
