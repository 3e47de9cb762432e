#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/pose/held_observations.hpp>
#include <limits>

namespace evmocap::pose {
namespace {

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::min();

}  // namespace

HeldObservations::HeldObservations(const MarkerModel& model, double hold_s)
    : hold_us_(std::llround(hold_s * 1e6)) {
  if (!(hold_s >= 0.0)) throw ConfigError("hold_s", "must be >= 0");
  for (const MarkerBody& body : model.bodies) {
    Body b;
    for (const MarkerLed& led : body.leds) b.ids.push_back(led.id);
    MarkerObservation none{};
    none.t_us = kNever;
    b.newest.assign(b.ids.size(), none);
    b.in_group.assign(b.ids.size(), 0);
    bodies_.push_back(std::move(b));
  }
}

std::span<const MarkerObservation> HeldObservations::gather(
    std::size_t body, std::span<const MarkerObservation> group) {
  Body& b = bodies_.at(body);
  gathered_.clear();
  std::fill(b.in_group.begin(), b.in_group.end(), 0);
  std::int64_t t_us = kNever;
  for (const MarkerObservation& o : group) {
    if (o.body != body) continue;
    gathered_.push_back(o);
    t_us = std::max(t_us, o.t_us);
    const auto led = std::find(b.ids.begin(), b.ids.end(), o.marker);
    if (led != b.ids.end()) b.in_group[static_cast<std::size_t>(led - b.ids.begin())] = 1;
  }
  if (gathered_.empty()) return {};
  for (std::size_t l = 0; l < b.ids.size(); ++l) {
    const MarkerObservation& held = b.newest[l];
    if (b.in_group[l] == 0 && held.t_us != kNever && held.t_us < t_us &&
        t_us - held.t_us <= hold_us_)
      gathered_.push_back(held);
  }
  for (const MarkerObservation& o : group) {
    if (o.body != body) continue;
    const auto led = std::find(b.ids.begin(), b.ids.end(), o.marker);
    if (led != b.ids.end()) b.newest[static_cast<std::size_t>(led - b.ids.begin())] = o;
  }
  return gathered_;
}

}  // namespace evmocap::pose
