#pragma once

// Windows on a time grid (internal to detect): the frames' and the rotor detector's windows
// start on multiples of their step, for negative times too.

#include <cstdint>

namespace evmocap::detect {

/// The multiple of `step` at or below `t`.
inline std::int64_t floor_to(std::int64_t t, std::int64_t step) {
  const std::int64_t q = t / step;
  return (q * step > t ? q - 1 : q) * step;
}

}  // namespace evmocap::detect
