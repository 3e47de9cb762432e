// Differential libFuzzer target for the LED pipeline: four LEDs blinking on a 64x48 sensor, each
// edge late by a latency the input gives, among noise events the input gives, tracked once in one
// batch and once in batches of sizes the input gives. The windows, the weights, the measured
// latency spread and so the observations depend on the events alone: both runs must agree.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <evmocap/markers/marker_tracker.hpp>
#include <span>
#include <vector>

namespace {

constexpr std::uint16_t kWidth = 64;
constexpr std::uint16_t kHeight = 48;
constexpr std::int64_t kDurationUs = 100000;

/// Reads the input a byte at a time, 0 once it runs out.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  std::uint8_t next() { return size_ == 0 ? 0 : data_[at_++ % size_]; }
  [[nodiscard]] bool more() const { return at_ < size_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_{0};
};

std::vector<evmocap::Event> stream(Bytes& bytes) {
  std::vector<evmocap::Event> events;
  const double frequencies_hz[] = {1150.0, 1475.0, 1890.0, 2820.0};
  for (int led = 0; led < 4; ++led) {
    const double period_us = 1e6 / frequencies_hz[led];
    const int x = 8 + 14 * led;
    const int y = 10 + 8 * led;
    for (int n = 0; n * period_us < kDurationUs; ++n)
      for (int edge = 0; edge < 2; ++edge)
        for (int dy = 0; dy < 3; ++dy)
          for (int dx = 0; dx < 3; ++dx) {
            const auto latency_us = static_cast<std::int64_t>(bytes.next() % 128);
            events.push_back({static_cast<std::int64_t>((n + 0.5 * edge) * period_us) + latency_us,
                              static_cast<std::uint16_t>(x + dx),
                              static_cast<std::uint16_t>(y + dy),
                              static_cast<std::uint8_t>(edge == 0 ? 1 : 0)});
          }
  }
  // Noise: 4 bytes an event, as long as the input lasts.
  for (int k = 0; k < 20000 && bytes.more(); ++k) {
    const std::int64_t t = (std::int64_t{bytes.next()} << 8 | bytes.next()) * kDurationUs / 65536;
    const std::uint8_t xy = bytes.next();
    const std::uint8_t rest = bytes.next();
    events.push_back({t, static_cast<std::uint16_t>(xy % kWidth),
                      static_cast<std::uint16_t>((xy / kWidth * 16 + (rest >> 1)) % kHeight),
                      static_cast<std::uint8_t>(rest & 1)});
  }
  std::stable_sort(
      events.begin(), events.end(),
      [](const evmocap::Event& a, const evmocap::Event& b) { return a.t_us < b.t_us; });
  return events;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Bytes bytes(data, size);
  const std::vector<evmocap::Event> events = stream(bytes);
  evmocap::MarkerModel model;
  model.bodies.push_back({"rig", {}});
  const double frequencies_hz[] = {1150.0, 1475.0, 1890.0, 2820.0};
  for (int k = 0; k < 4; ++k)
    model.bodies[0].leds.push_back({k, frequencies_hz[k], {0.1 * k, 0.02 * k * k, 0.0}});
  const auto track = [&](bool whole) {
    evmocap::markers::MarkerTracker tracker(evmocap::SensorGeometry{kWidth, kHeight}, model, {});
    std::vector<evmocap::MarkerObservation> seen;
    const auto keep = [&](std::span<const evmocap::MarkerObservation> o) {
      seen.insert(seen.end(), o.begin(), o.end());
    };
    for (std::size_t at = 0; at < events.size();) {
      const std::size_t n =
          whole ? events.size() : std::min<std::size_t>(1 + bytes.next() * 16, events.size() - at);
      tracker.add(evmocap::EventSpan(events).subspan(at, n), keep);
      at += n;
    }
    return std::pair{seen, tracker.period_floor_us()};
  };
  const auto [whole, whole_floor] = track(true);
  const auto [pieces, pieces_floor] = track(false);
  if (whole.size() != pieces.size() || whole_floor != pieces_floor) __builtin_trap();
  for (std::size_t i = 0; i < whole.size(); ++i)
    if (whole[i].t_us != pieces[i].t_us || whole[i].marker != pieces[i].marker ||
        whole[i].u_px != pieces[i].u_px || whole[i].v_px != pieces[i].v_px ||
        whole[i].quality != pieces[i].quality)
      __builtin_trap();
  return 0;
}
