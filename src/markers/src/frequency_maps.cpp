#include <algorithm>
#include <evmocap/core/error.hpp>
#include <evmocap/markers/frequency_maps.hpp>

namespace evmocap::markers {

FrequencyMaps::FrequencyMaps(SensorGeometry geometry, std::vector<double> frequencies_hz,
                             FrequencyMapConfig config)
    : config_(config),
      frequencies_hz_(std::move(frequencies_hz)),
      width_(geometry.width),
      height_(geometry.height),
      pixel_count_(static_cast<std::size_t>(geometry.width) * geometry.height),
      window_us_(static_cast<std::int64_t>(std::llround(config.window_us))),
      transitions_(geometry) {
  if (pixel_count_ == 0) throw ConfigError("geometry", "the sensor has no pixels");
  if (frequencies_hz_.empty()) throw ConfigError("frequencies_hz", "no target frequency");
  if (!(config_.sigma_hz > 0.0)) throw ConfigError("sigma_hz", "must be > 0");
  if (window_us_ <= 0) throw ConfigError("window_us", "must be >= 1");
  if (config_.maxima_per_frequency < 1) throw ConfigError("maxima_per_frequency", "must be >= 1");
  if (config_.centroid_radius_px < 0) throw ConfigError("centroid_radius_px", "must be >= 0");
  for (const double f : frequencies_hz_) {
    if (!(f > 0.0) || !std::isfinite(f)) throw ConfigError("frequency_hz", "must be > 0");
    const double period = 1e6 / f;
    periods_us_.push_back(period);
    // A Gaussian of sigma_hz in frequency is one of period * sigma_hz / f in period.
    period_sigma_us_.push_back(period * config_.sigma_hz / f);
  }
  maps_.assign(pixel_count_ * frequencies_hz_.size(), 0.0f);
}

void FrequencyMaps::close_window() {
  candidates_.clear();
  std::sort(touched_.begin(), touched_.end());  // groups the cells map by map
  const auto radius = static_cast<long>(config_.centroid_radius_px);
  const double min_separation2 = config_.min_separation_px * config_.min_separation_px;
  std::size_t begin = 0;
  while (begin < touched_.size()) {
    const std::size_t target = touched_[begin] / pixel_count_;
    std::size_t end = begin;
    while (end < touched_.size() && touched_[end] / pixel_count_ == target) ++end;
    const float* map = &maps_[target * pixel_count_];
    order_.assign(touched_.begin() + static_cast<std::ptrdiff_t>(begin),
                  touched_.begin() + static_cast<std::ptrdiff_t>(end));
    std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) {
      return maps_[a] > maps_[b] || (maps_[a] == maps_[b] && a < b);
    });
    const std::size_t first_candidate = candidates_.size();
    for (const std::uint32_t cell : order_) {
      if (candidates_.size() - first_candidate >=
          static_cast<std::size_t>(config_.maxima_per_frequency))
        break;
      const std::size_t pixel = cell - target * pixel_count_;
      const auto x = static_cast<long>(pixel % width_);
      const auto y = static_cast<long>(pixel / width_);
      bool near_stronger = false;
      for (std::size_t c = first_candidate; c < candidates_.size(); ++c) {
        const double dx = candidates_[c].u_px - static_cast<double>(x);
        const double dy = candidates_[c].v_px - static_cast<double>(y);
        if (dx * dx + dy * dy < min_separation2) near_stronger = true;
      }
      if (near_stronger) continue;
      double sum = 0.0;
      double sum_x = 0.0;
      double sum_y = 0.0;
      for (long yy = std::max(0L, y - radius); yy <= std::min<long>(y + radius, long(height_) - 1);
           ++yy)
        for (long xx = std::max(0L, x - radius); xx <= std::min<long>(x + radius, long(width_) - 1);
             ++xx) {
          const double w =
              map[static_cast<std::size_t>(yy) * width_ + static_cast<std::size_t>(xx)];
          sum += w;
          sum_x += w * static_cast<double>(xx);
          sum_y += w * static_cast<double>(yy);
        }
      if (sum < config_.min_weight) break;  // the rest are weaker still
      candidates_.push_back({newest_us_, target, sum_x / sum, sum_y / sum, sum});
    }
    begin = end;
  }
  for (const std::uint32_t cell : touched_) maps_[cell] = 0.0f;
  touched_.clear();
}

}  // namespace evmocap::markers
