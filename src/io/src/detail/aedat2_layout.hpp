#pragma once

// Internal: AEDAT 2.0 address layouts, shared by the reader and the writer.
//
// Orientation follows jAER, the tool that writes these files, and iniVation's dv-processing:
// the raw column is mirrored (x = width - 1 - raw_x) and rows count from the bottom, which we
// turn round so that (0, 0) is the top-left pixel like every other format here. The DVS128's
// polarity bit is ON when clear ("The ON events have raw polarity 0", jAER DVS128.java); the
// DAVIS polarity bit 11 is ON when set.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "text_util.hpp"

namespace evmocap::io::detail {

struct Aedat2Layout {
  std::uint32_t x_shift;
  std::uint32_t x_mask;
  std::uint32_t y_shift;
  std::uint32_t y_mask;
  std::uint32_t polarity_bit;
  bool on_when_set;
  std::uint32_t other_mask;    ///< records with any of these bits are not pixels (APS, IMU)
  std::uint32_t trigger_mask;  ///< records with these bits (and no other_mask bit) are triggers
  SensorGeometry geometry;
  const char* chip;

  [[nodiscard]] std::uint32_t encode(const Event& e) const {
    const std::uint32_t raw_x = geometry.width - 1u - e.x;
    const std::uint32_t raw_y = geometry.height - 1u - e.y;
    const bool bit = on_when_set ? e.polarity == kOn : e.polarity == kOff;
    return raw_x << x_shift | raw_y << y_shift | (bit ? 1u : 0u) << polarity_bit;
  }
};

inline constexpr Aedat2Layout kDvs128Layout{
    1, 0x7F, 8, 0x7F, 0, false, 0xFFFF0000u, 0x8000u, SensorGeometry{128, 128}, "DVS128"};

inline Aedat2Layout davis_layout(SensorGeometry geometry) {
  return Aedat2Layout{12, 0x3FF, 22, 0x1FF, 11, true, 0x80000000u, 0x400u, geometry, "DAVIS"};
}

/// Sensor sizes of iniVation chips by (part of) their name, as headers spell them.
inline std::optional<SensorGeometry> inivation_geometry(std::string_view name) {
  const std::string n = to_lower(name);
  if (n.find("dvs128") != std::string::npos || n.find("tmpdiff128") != std::string::npos) {
    return SensorGeometry{128, 128};
  }
  if (n.find("davis240") != std::string::npos) return SensorGeometry{240, 180};
  if (n.find("davis346") != std::string::npos) return SensorGeometry{346, 260};
  if (n.find("davis640") != std::string::npos) return SensorGeometry{640, 480};
  if (n.find("davis208") != std::string::npos) return SensorGeometry{208, 192};
  if (n.find("davis128") != std::string::npos) return SensorGeometry{128, 128};
  if (n.find("dvxplorer_lite") != std::string::npos ||
      n.find("dvxplorer lite") != std::string::npos) {
    return SensorGeometry{320, 240};
  }
  if (n.find("dvxplorer") != std::string::npos || n.find("dvxp") != std::string::npos) {
    return SensorGeometry{640, 480};
  }
  return std::nullopt;
}

}  // namespace evmocap::io::detail
