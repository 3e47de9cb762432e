#pragma once

/// @file
/// @brief The event: 16 bytes, time first, trivially copyable; owned buffers and span views.

#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

namespace evmocap {

/// @brief Polarity values of Event::polarity.
inline constexpr std::uint8_t kOff = 0;
inline constexpr std::uint8_t kOn = 1;

/// @brief One change-detection event: time in microseconds, pixel, polarity (kOn or kOff).
/// Deliberately an aggregate without default member initializers, so that large scratch
/// buffers of events can be allocated without being zeroed; always brace-initialize it.
struct Event {
  std::int64_t t_us;      ///< sensor time, microseconds
  std::uint16_t x;        ///< column, 0 at the left
  std::uint16_t y;        ///< row, 0 at the top
  std::uint8_t polarity;  ///< kOn (brighter) or kOff (darker)

  friend constexpr bool operator==(const Event& a, const Event& b) {
    return a.t_us == b.t_us && a.x == b.x && a.y == b.y && a.polarity == b.polarity;
  }
};

static_assert(sizeof(Event) == 16, "Event must stay 16 bytes");
static_assert(alignof(Event) == 8);
static_assert(offsetof(Event, t_us) == 0, "time comes first");
static_assert(offsetof(Event, x) == 8 && offsetof(Event, y) == 10 &&
              offsetof(Event, polarity) == 12);
static_assert(std::is_trivial_v<Event>, "Event must be trivial (cheap scratch buffers)");
static_assert(std::is_trivially_copyable_v<Event>);
static_assert(std::is_standard_layout_v<Event>);

/// @brief An external trigger edge (sync input) reported by the sensor.
struct Trigger {
  std::int64_t t_us;     ///< sensor time, microseconds
  std::uint8_t channel;  ///< trigger input id
  std::uint8_t value;    ///< 1 rising edge, 0 falling edge

  friend constexpr bool operator==(const Trigger&, const Trigger&) = default;
};
static_assert(sizeof(Trigger) == 16);
static_assert(std::is_trivial_v<Trigger>);

/// @brief Owned, contiguous events in time order.
using EventBuffer = std::vector<Event>;
/// @brief A non-owning view of events in time order; what stages take.
using EventSpan = std::span<const Event>;

/// @brief Sensor size in pixels.
struct SensorGeometry {
  std::uint16_t width{0};   ///< columns
  std::uint16_t height{0};  ///< rows

  friend constexpr bool operator==(const SensorGeometry&, const SensorGeometry&) = default;
  /// @return true when (x, y) lies on the sensor.
  [[nodiscard]] constexpr bool contains(std::uint32_t x, std::uint32_t y) const {
    return x < width && y < height;
  }
};

}  // namespace evmocap
