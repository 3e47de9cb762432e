#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/blade_pass.hpp>

namespace evmocap::detect {

BladePassPixels::BladePassPixels(std::size_t pixels, double min_blade_pass_hz,
                                 double max_blade_pass_hz, double period_tolerance) {
  if (!(min_blade_pass_hz > 0.0) || !(max_blade_pass_hz > min_blade_pass_hz))
    throw ConfigError("blade_pass_hz", "needs 0 < min < max");
  if (!(period_tolerance > 0.0 && period_tolerance < 1.0))
    throw ConfigError("period_tolerance", "must lie in (0, 1)");
  min_period_us_ = static_cast<std::uint32_t>(std::floor(1e6 / max_blade_pass_hz));
  max_period_us_ = static_cast<std::uint32_t>(std::ceil(1e6 / min_blade_pass_hz));
  tolerance_ = period_tolerance;
  polarity_.assign(pixels, 2);
  last_rise_.assign(pixels, 0);
  period_.assign(pixels, 0);
}

}  // namespace evmocap::detect
