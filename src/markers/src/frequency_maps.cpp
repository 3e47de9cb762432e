#include <algorithm>
#include <bit>
#include <cstring>
#include <evmocap/core/error.hpp>
#include <evmocap/markers/frequency_maps.hpp>
#include <limits>
#include <span>

#if defined(__x86_64__) && defined(__GNUC__)
#define EVMOCAP_MAPS_SIMD 1
#else
#define EVMOCAP_MAPS_SIMD 0
#endif

namespace evmocap::markers {

// The least support of a target too slow for min_weight on one pixel: one well-matched
// transition; and how many sigmas its frequency must be for that (a narrow band).
constexpr double kOneTransition = 0.9;
constexpr double kNarrowBandSigmas = 10.0;

FrequencyMaps::FrequencyMaps(SensorGeometry geometry, std::vector<double> frequencies_hz,
                             FrequencyMapConfig config, BlinkCodes codes)
    : config_(config),
      frequencies_hz_(std::move(frequencies_hz)),
      width_(geometry.width),
      height_(geometry.height),
      pixel_count_(static_cast<std::size_t>(geometry.width) * geometry.height),
      window_us_(static_cast<std::int64_t>(std::llround(config.window_us))),
      transitions_(geometry),
      frequency_targets_(frequencies_hz_.size()),
      targets_(frequencies_hz_.size() + codes.codes.size()),
      row_stride_((targets_ + kLanes - 1) / kLanes * kLanes),
      vector_(vector_for(row_stride_)) {
  if (pixel_count_ == 0) throw ConfigError("geometry", "the sensor has no pixels");
  if (targets_ == 0) throw ConfigError("frequencies_hz", "no target frequency or blink code");
  if (!(config_.sigma_hz > 0.0)) throw ConfigError("sigma_hz", "must be > 0");
  if (!(config_.timestamp_resolution_us > 0.0))
    throw ConfigError("timestamp_resolution_us", "must be > 0");
  if (!(config_.min_period_sigma_us >= 0.0) || !std::isfinite(config_.min_period_sigma_us))
    throw ConfigError("min_period_sigma_us", "must be >= 0");
  if (!(config_.max_period_sigma_us >= config_.min_period_sigma_us) ||
      !std::isfinite(config_.max_period_sigma_us))
    throw ConfigError("max_period_sigma_us", "must be >= min_period_sigma_us");
  if (window_us_ <= 0) throw ConfigError("window_us", "must be >= 1");
  if (config_.maxima_per_frequency < 1) throw ConfigError("maxima_per_frequency", "must be >= 1");
  if (!(config_.cell_support_peaks >= 1.0)) throw ConfigError("cell_support_peaks", "must be >= 1");
  if (config_.centroid_radius_px < 0) throw ConfigError("centroid_radius_px", "must be >= 0");
  if (config_.max_centroid_radius_px < config_.centroid_radius_px)
    throw ConfigError("max_centroid_radius_px", "must be >= centroid_radius_px");
  if (!(config_.lit_ring_share > 0.0 && config_.lit_ring_share <= 1.0))
    throw ConfigError("lit_ring_share", "must be in (0, 1]");
  if (config_.subpixel_centring_steps < 0)
    throw ConfigError("subpixel_centring_steps", "must be >= 0");
  for (const double f : frequencies_hz_) {
    if (!(f > 0.0) || !std::isfinite(f)) throw ConfigError("frequency_hz", "must be > 0");
    periods_us_.push_back(1e6 / f);
    // A pixel sees about 2 f window transitions (rises and falls) a window: an LED too slow to
    // reach min_weight on one pixel (a small or far one) needs only a transition or two, where
    // its band is narrow enough (f >= 10 sigma) that clutter's intervals rarely fall in it.
    const double per_pixel = 2.0 * f * config_.window_us * 1e-6;
    min_weight_.push_back(f >= kNarrowBandSigmas * config_.sigma_hz
                              ? std::clamp(per_pixel, std::min(config_.min_weight, kOneTransition),
                                           config_.min_weight)
                              : config_.min_weight);
  }
  min_weight_.resize(targets_, config_.min_weight);  // blink codes
  period_floor_us_ = config_.min_period_sigma_us;
  if (config_.measure_interval_spread) spread_sums_.resize(frequency_targets_);
  set_period_tolerances();
  if (!codes.codes.empty()) {
    codes_.emplace(geometry, codes.carrier_hz, std::move(codes.codes), config_.code_tolerance);
    // A code's intervals are whole carrier periods; a frequency they would feed cannot be told
    // from the codes.
    for (std::size_t k = 0; k < frequency_targets_; ++k)
      for (int n = 1; n <= codes_->longest_gap(); ++n)
        if (interval_weight(1e6 * n / codes_->carrier_hz(), k) > 0.05)
          throw ConfigError("frequency_hz", "an LED at " + std::to_string(frequencies_hz_[k]) +
                                                " Hz is too near a blink code's interval of " +
                                                std::to_string(n) + " carrier periods (" +
                                                std::to_string(codes_->carrier_hz() / n) + " Hz)");
  }
  if (config_.measure_interval_spread) watch_target_.assign(pixel_count_, 0);
  slot_of_pixel_.assign(pixel_count_, 0);
  slot_weights_.assign(1024 * row_stride_, 0.0f);
  while (std::ldexp(1.0, static_cast<int>(grid_shift_) + 1) * std::sqrt(2.0) <
             config_.min_separation_px &&
         grid_shift_ < 10)
    ++grid_shift_;
  const std::size_t cell_px = std::size_t{1} << grid_shift_;
  grid_width_ = (width_ + cell_px - 1) / cell_px;
  const std::size_t grid_cells = grid_width_ * ((height_ + cell_px - 1) / cell_px);
  grid_.assign(grid_cells * 3 * row_stride_, 0u);
  cell_touched_.assign(grid_cells, 0);
  build_table();
}

void FrequencyMaps::set_period_tolerances() {
  const double rounding_sigma_us = this->rounding_sigma_us();
  period_sigma_us_.clear();
  for (std::size_t k = 0; k < frequency_targets_; ++k) {
    // A Gaussian of sigma_hz in frequency is one of period * sigma_hz / f in period.
    const double period = periods_us_[k];
    // The floor keeps neighbouring targets at least two tolerances apart.
    double nearest_us = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < frequency_targets_; ++j)
      if (j != k) nearest_us = std::min(nearest_us, std::abs(periods_us_[j] - period));
    const double floor_us = std::min(period_floor_us_, 0.5 * nearest_us);
    const double sigma_us =
        std::max({period * config_.sigma_hz / frequencies_hz_[k], floor_us, rounding_sigma_us});
    period_sigma_us_.push_back(sigma_us);
    // A watched interval counts up to half the way to another target's period, within the
    // weighed band (intervals beyond it are not kept), a quarter of the period, and 4 floors
    // (past which clutter's intervals, spread evenly, outweigh an LED's tail).
    if (k < spread_sums_.size())
      spread_sums_[k].reach_us =
          std::min({0.5 * nearest_us, 3.5 * sigma_us, 0.25 * period,
                    4.0 * std::max(period_floor_us_, 2.0 * rounding_sigma_us)});
  }
}

void FrequencyMaps::watch_leds(std::span<const WatchedLed> leds) {
  if (!config_.measure_interval_spread) return;
  for (const std::uint32_t pixel : watched_pixels_) watch_target_[pixel] = 0;
  watched_pixels_.clear();
  // Watching costs a look-up per near transition: every window at first, then one in 32 (the
  // spread is the sensor's, and changes slowly if at all).
  constexpr std::uint64_t kFirstWindows = 64;
  constexpr std::uint64_t kLaterOneIn = 32;
  if (windows_closed_ >= kFirstWindows && windows_closed_ % kLaterOneIn != 0) return;
  for (const WatchedLed& led : leds) {
    if (led.target >= frequency_targets_ || led.target >= 255) continue;
    if (!(led.u_px >= 0.0 && led.v_px >= 0.0)) continue;  // also NaN
    const auto x = static_cast<long>(std::lround(led.u_px));
    const auto y = static_cast<long>(std::lround(led.v_px));
    for (long yy = std::max(0L, y - 1); yy <= std::min(y + 1, long(height_) - 1); ++yy)
      for (long xx = std::max(0L, x - 1); xx <= std::min(x + 1, long(width_) - 1); ++xx) {
        const auto pixel = static_cast<std::uint32_t>(static_cast<std::size_t>(yy) * width_ +
                                                      static_cast<std::size_t>(xx));
        if (watch_target_[pixel] == 0) watched_pixels_.push_back(pixel);
        watch_target_[pixel] = static_cast<std::uint8_t>(led.target + 1);
      }
  }
}

void FrequencyMaps::watch_intervals(
    std::span<const TransitionDetector::PixelInterval> transitions) {
  for (const TransitionDetector::PixelInterval& t : transitions) {
    const std::uint8_t watched = watch_target_[std::size_t{t.y} * width_ + t.x];
    if (watched == 0 || t.interval_us == 0) continue;
    SpreadSums& sums = spread_sums_[watched - 1u];
    const double distance_us =
        std::abs(static_cast<double>(t.interval_us) - periods_us_[watched - 1u]);
    if (distance_us > sums.reach_us) continue;
    sums.count += 1.0;
    sums.distance_us += distance_us;
  }
}

void FrequencyMaps::update_spread() {
  // The difference of two latencies: a Laplace distribution of scale b, here cut at each
  // target's reach R. Its log-likelihood, -n ln(b (1 - exp(-R / b))) - (summed distance) / b
  // summed over the targets, is concave in 1 / b: a golden-section search finds its maximum.
  // Only a target whose reach is well past the scale sees the tails that tell the scale: one
  // cut short of it looks even, whatever the scale, and would pull a pooled fit wide. So the
  // targets are taken by reach, farthest first, and the fit of the most of them that all reach
  // 1.5 b is kept.
  constexpr double kLeastCount = 500.0;
  constexpr double kLeastReachScales = 1.5;
  by_reach_.clear();
  for (std::size_t k = 0; k < spread_sums_.size(); ++k)
    if (spread_sums_[k].count > 0.0) by_reach_.push_back(k);
  std::sort(by_reach_.begin(), by_reach_.end(), [&](std::size_t a, std::size_t b) {
    return spread_sums_[a].reach_us > spread_sums_[b].reach_us;
  });
  double scale_us = 0.0;  // 0: no fit holds
  double count = 0.0;
  for (std::size_t taken = 1; taken <= by_reach_.size(); ++taken) {
    const std::span<const std::size_t> fitted(by_reach_.data(), taken);
    count += spread_sums_[by_reach_[taken - 1]].count;
    if (count < kLeastCount) continue;
    const auto log_likelihood = [&](double inverse_b) {
      double sum = 0.0;
      for (const std::size_t k : fitted) {
        const SpreadSums& sums = spread_sums_[k];
        sum += sums.count * std::log(inverse_b / -std::expm1(-sums.reach_us * inverse_b)) -
               sums.distance_us * inverse_b;
      }
      return sum;
    };
    double low = 1.0 / 1000.0;
    double high = 2.0;
    const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
    for (int step = 0; step < 60; ++step) {
      const double a = high - golden * (high - low);
      const double b = low + golden * (high - low);
      if (log_likelihood(a) < log_likelihood(b))
        low = a;
      else
        high = b;
    }
    const double fitted_us = 2.0 / (low + high);
    // The shortest reach taken is the last one's.
    if (spread_sums_[by_reach_[taken - 1]].reach_us >= kLeastReachScales * fitted_us)
      scale_us = fitted_us;
  }
  if (scale_us > 0.0) interval_spread_us_ = std::sqrt(2.0) * scale_us;  // a Laplace's sigma
  for (SpreadSums& sums : spread_sums_) {                               // older windows count less
    sums.count *= 0.75;
    sums.distance_us *= 0.75;
  }
  // A clock tick coarser than 1 us spreads the intervals too, and is allowed for on its own
  // (set_period_tolerances): the floor takes the rest. Rounded times make intervals a tick
  // apart and nothing between, which the fit reads as 2.1 times their sigma (a 100 us tick:
  // 87 us); that much is taken off.
  constexpr double kTickAsRead = 2.5;
  const double tick_us = kTickAsRead * rounding_sigma_us();
  const double latency_spread_us =
      std::sqrt(std::max(0.0, interval_spread_us_ * interval_spread_us_ - tick_us * tick_us));
  const double floor_us =
      std::clamp(latency_spread_us, config_.min_period_sigma_us, config_.max_period_sigma_us);
  if (std::abs(floor_us - period_floor_us_) <= 0.1 * period_floor_us_) return;
  period_floor_us_ = floor_us;
  set_period_tolerances();
  build_table();
}

void FrequencyMaps::set_timestamp_resolution_us(double resolution_us) {
  if (!(resolution_us > 0.0)) throw ConfigError("timestamp_resolution_us", "must be > 0");
  config_.timestamp_resolution_us = resolution_us;
  set_period_tolerances();
  build_table();
}

double FrequencyMaps::interval_weight(double interval_us, std::size_t target) const {
  const auto gaussian = [](double x, double mean, double sigma) {
    const double z = (x - mean) / sigma;
    return z * z > 18.0 ? 0.0 : std::exp(-0.5 * z * z);
  };
  const double period = periods_us_[target];
  const double sigma = period_sigma_us_[target];
  double w = gaussian(interval_us, period, sigma);
  if (config_.alias_weight > 0.0)
    w = std::max(w, config_.alias_weight * gaussian(interval_us, 2.0 * period, 2.0 * sigma));
  return w;
}

void FrequencyMaps::build_table() {
  // Intervals are whole microseconds, so every weight is known in advance: past the last
  // interval any target can use (twice the longest period, plus 6 sigma), nothing counts.
  double longest_us = 0.0;
  for (std::size_t k = 0; k < periods_us_.size(); ++k)
    longest_us = std::max(longest_us, 2.0 * (periods_us_[k] + 6.0 * period_sigma_us_[k]));
  constexpr double kMaxTableUs = 4e6;  // a 0.5 Hz LED; slower ones are not markers
  const auto intervals = static_cast<std::size_t>(std::ceil(std::min(longest_us, kMaxTableUs))) + 2;
  table_begin_.assign(intervals + 1, 0);
  table_.clear();
  for (std::size_t interval = 0; interval < intervals; ++interval) {
    table_begin_[interval] = static_cast<std::uint32_t>(table_.size());
    if (interval == 0) continue;
    for (std::size_t k = 0; k < periods_us_.size(); ++k) {
      const double w = interval_weight(static_cast<double>(interval), k);
      if (w >= 1e-3) table_.push_back({static_cast<std::uint32_t>(k), static_cast<float>(w)});
    }
  }
  table_begin_[intervals] = static_cast<std::uint32_t>(table_.size());
  interval_weighed_.assign(intervals, 0);  // interval 0 (the first of its kind) stays 0
  for (std::size_t interval = 0; interval < intervals; ++interval)
    interval_weighed_[interval] = table_begin_[interval] != table_begin_[interval + 1] ? 1u : 0u;
  dense_table_.clear();
  if (intervals * row_stride_ * sizeof(float) <= kDenseTableBytesMax) {
    dense_table_.assign(intervals * row_stride_, 0.0f);
    for (std::size_t interval = 0; interval < intervals; ++interval)
      for (std::uint32_t j = table_begin_[interval]; j < table_begin_[interval + 1]; ++j)
        dense_table_[interval * row_stride_ + table_[j].target] = table_[j].weight;
  }
  // Two frequencies that weigh one interval are rivals: either's LED feeds the other's map.
  rivals_.assign(targets_, {});
  for (std::size_t interval = 0; interval < intervals; ++interval)
    for (std::uint32_t a = table_begin_[interval]; a < table_begin_[interval + 1]; ++a)
      for (std::uint32_t b = table_begin_[interval]; b < table_begin_[interval + 1]; ++b) {
        std::vector<std::uint32_t>& rivals = rivals_[table_[a].target];
        if (a != b && std::find(rivals.begin(), rivals.end(), table_[b].target) == rivals.end())
          rivals.push_back(table_[b].target);
      }
}

void FrequencyMaps::close_window() {
  candidates_.clear();
  find_grid_bests();
  find_maxima();
  ++windows_closed_;
  constexpr std::uint32_t kWatchedWindowsPerFit = 32;
  if (!watched_pixels_.empty() && ++watched_windows_ % kWatchedWindowsPerFit == 0) update_spread();
  for (const std::uint32_t cell : touched_cells_) {
    std::uint32_t* const peaks = grid_.data() + std::size_t{cell} * 3 * row_stride_;
    std::fill_n(peaks, row_stride_, 0u);  // 0.0f's bits
    std::fill_n(peaks + 2 * row_stride_, row_stride_, 0u);
    cell_touched_[cell] = 0;
  }
  touched_cells_.clear();
  for (std::size_t s = 0; s < slot_count_; ++s) slot_of_pixel_[slot_pixels_[s].pixel] = 0;
  slot_count_ = 0;
}

namespace {

// A row's cells 4, (AVX2) 8 or (AVX-512) 16 at a time: the row stride is a multiple of 4.
using Weights4 = float __attribute__((vector_size(16)));
using Pixels4 = std::uint32_t __attribute__((vector_size(16)));
using Weights8 = float __attribute__((vector_size(32)));
using Pixels8 = std::uint32_t __attribute__((vector_size(32)));
using Weights16 = float __attribute__((vector_size(64)));
using Pixels16 = std::uint32_t __attribute__((vector_size(64)));

#if EVMOCAP_MAPS_SIMD
bool avx512_available() {
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") != 0;
  }();
  return available;
}
bool avx2_available() {
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return available;
}
#endif

/// One grid cell's strongest pixel and sum for the targets [k, k + width of W) of one row.
template <class W, class P>
[[gnu::always_inline]] inline void add_to_grid_cell(std::size_t k, std::uint32_t row_pixel,
                                                    const float* row, std::uint32_t* best_weight,
                                                    std::uint32_t* best_pixel, std::uint32_t* sum) {
  // Vectors are made here, not passed: a vector argument wider than the caller's target would
  // change the ABI (Clang's -Wpsabi).
  const P pixel = P{} + row_pixel;
  W weights;
  W bests;
  P pixels;
  W sums;
  std::memcpy(&weights, row + k, sizeof(W));
  std::memcpy(&bests, best_weight + k, sizeof(W));
  std::memcpy(&pixels, best_pixel + k, sizeof(P));
  std::memcpy(&sums, sum + k, sizeof(W));
  const auto stronger = __builtin_bit_cast(P, weights > bests);  // all ones or zero
  const P kept =
      (__builtin_bit_cast(P, weights) & stronger) | (__builtin_bit_cast(P, bests) & ~stronger);
  const P kept_pixels = (pixel & stronger) | (pixels & ~stronger);
  sums += weights;
  std::memcpy(best_weight + k, &kept, sizeof(P));
  std::memcpy(best_pixel + k, &kept_pixels, sizeof(P));
  std::memcpy(sum + k, &sums, sizeof(W));
}

/// Each grid cell's strongest pixel per target over the window's rows, a vector of targets at a
/// time (and a row's last 4 targets 4 at a time when the vector is wider). Pointers come as
/// arguments: GCC would reload members after each store. Inlined only, and without lambdas:
/// code outside the caller's target attribute would split its wide vectors into SSE halves.
template <class Weights, class Pixels>
[[gnu::always_inline]] inline void grid_bests_pass(std::span<const detail::SlotPixel> slots,
                                                   const float* row, std::size_t stride,
                                                   std::uint32_t* grid) {
  static_assert(sizeof(Weights) == sizeof(Pixels));
  constexpr std::size_t kWidth = sizeof(Weights) / sizeof(float);
  const std::size_t wide_end = stride / kWidth * kWidth;
  for (const detail::SlotPixel& slot : slots) {
    std::uint32_t* const best_weight = grid + std::size_t{slot.grid_cell} * 3 * stride;
    std::uint32_t* const best_pixel = best_weight + stride;
    std::uint32_t* const sum = best_weight + 2 * stride;
    for (std::size_t k = 0; k < wide_end; k += kWidth)
      add_to_grid_cell<Weights, Pixels>(k, slot.pixel, row, best_weight, best_pixel, sum);
    for (std::size_t k = wide_end; k < stride; k += 4)
      add_to_grid_cell<Weights4, Pixels4>(k, slot.pixel, row, best_weight, best_pixel, sum);
    row += stride;
  }
}

/// Adds one row of table weights to a pixel's cells [0, width of L), zeroing them first where
/// `kept_bits` is 0 (a row new in the window).
template <class L, class B>
[[gnu::always_inline]] inline void add_weights(float* cells, const float* weights,
                                               std::uint32_t kept_bits) {
  const B kept = B{} + kept_bits;
  L sum;
  L weight;
  std::memcpy(&sum, cells, sizeof(L));
  std::memcpy(&weight, weights, sizeof(L));
  sum = __builtin_bit_cast(L, __builtin_bit_cast(B, sum) & kept) + weight;
  std::memcpy(cells, &sum, sizeof(L));
}

void grid_bests_portable(std::span<const detail::SlotPixel> slots, const float* rows,
                         std::size_t stride, std::uint32_t* grid) {
  grid_bests_pass<Weights4, Pixels4>(slots, rows, stride, grid);
}

#if EVMOCAP_MAPS_SIMD
__attribute__((target("avx2"))) void grid_bests_avx2(std::span<const detail::SlotPixel> slots,
                                                     const float* rows, std::size_t stride,
                                                     std::uint32_t* grid) {
  grid_bests_pass<Weights8, Pixels8>(slots, rows, stride, grid);
}

__attribute__((target("avx512f"))) void grid_bests_avx512(std::span<const detail::SlotPixel> slots,
                                                          const float* rows, std::size_t stride,
                                                          std::uint32_t* grid) {
  grid_bests_pass<Weights16, Pixels16>(slots, rows, stride, grid);
}
#else
constexpr auto grid_bests_avx2 = grid_bests_portable;
constexpr auto grid_bests_avx512 = grid_bests_portable;
#endif

}  // namespace

FrequencyMaps::Vector FrequencyMaps::vector_for(std::size_t row_stride) {
#if EVMOCAP_MAPS_SIMD
  if (row_stride % 16 == 0 && avx512_available()) return Vector::kAvx512;
  if (row_stride >= 8 && avx2_available()) return Vector::kAvx2;
#else
  (void)row_stride;
#endif
  return Vector::kPortable;
}

template <class Lanes, class Bits, std::size_t kStride>
[[gnu::always_inline]] inline void FrequencyMaps::weigh_near_dense(std::size_t count) {
  static_assert(sizeof(Lanes) == sizeof(Bits));
  constexpr std::size_t kWidth = sizeof(Lanes) / sizeof(float);
  const float* const table = dense_table_.data();
  // A stride known at compile time unrolls the row into straight code: the loop's own
  // instructions were a good part of each transition's.
  const std::size_t stride = kStride != 0 ? kStride : row_stride_;
  const std::size_t wide_end = stride / kWidth * kWidth;
  RowAllocator rows = row_allocator();
  for (const NearTransition& t : std::span(near_).first(count)) {
    const Row row = rows.row_of(t.x, t.y);
    // A new row's cells are masked to zero (an earlier window's weights), without a branch.
    const std::uint32_t kept = row.is_new - 1u;  // all ones unless new
    const float* const weights = table + std::size_t{t.interval_us} * stride;
    for (std::size_t k = 0; k < wide_end; k += kWidth)
      add_weights<Lanes, Bits>(row.cells + k, weights + k, kept);
    for (std::size_t k = wide_end; k < stride; k += 4)
      add_weights<Weights4, Pixels4>(row.cells + k, weights + k, kept);
  }
  slot_count_ = rows.slot_count;
}

template <class Lanes, class Bits>
[[gnu::always_inline]] inline void FrequencyMaps::weigh_near_dense_by_stride(std::size_t count) {
  switch (row_stride_) {
    case 4:
      return weigh_near_dense<Lanes, Bits, 4>(count);
    case 8:
      return weigh_near_dense<Lanes, Bits, 8>(count);
    case 12:
      return weigh_near_dense<Lanes, Bits, 12>(count);
    case 16:
      return weigh_near_dense<Lanes, Bits, 16>(count);
    case 24:
      return weigh_near_dense<Lanes, Bits, 24>(count);
    case 32:
      return weigh_near_dense<Lanes, Bits, 32>(count);
    default:
      return weigh_near_dense<Lanes, Bits, 0>(count);
  }
}

#if EVMOCAP_MAPS_SIMD
__attribute__((target("avx2"))) void FrequencyMaps::weigh_near_dense_avx2(std::size_t count) {
  weigh_near_dense_by_stride<Weights8, Pixels8>(count);
}
__attribute__((target("avx512f"))) void FrequencyMaps::weigh_near_dense_avx512(std::size_t count) {
  weigh_near_dense_by_stride<Weights16, Pixels16>(count);
}
#else
void FrequencyMaps::weigh_near_dense_avx2(std::size_t count) {
  weigh_near_dense_by_stride<Weights4, Pixels4>(count);
}
void FrequencyMaps::weigh_near_dense_avx512(std::size_t count) {
  weigh_near_dense_by_stride<Weights4, Pixels4>(count);
}
#endif

void FrequencyMaps::weigh_near(std::size_t count) {
  if (dense_table_.empty()) {
    const TableEntry* const table = table_.data();
    for (const NearTransition& t : std::span(near_).first(count)) {
      float* const cells = cells_of(t.x, t.y);
      for (std::uint32_t j = table_begin_[t.interval_us]; j < table_begin_[t.interval_us + 1]; ++j)
        cells[table[j].target] += table[j].weight;
    }
    return;
  }
  switch (vector_) {
    case Vector::kAvx512:
      weigh_near_dense_avx512(count);
      return;
    case Vector::kAvx2:
      weigh_near_dense_avx2(count);
      return;
    case Vector::kPortable:
      weigh_near_dense_by_stride<Weights4, Pixels4>(count);
      return;
  }
}

void FrequencyMaps::find_grid_bests() {
  // One pass over the window's rows costs less than keeping every cell's best up to date as
  // each weight grows: most pixels are weighed once or twice a window, and the best is a chain
  // of dependent loads and stores through the cell.
  const std::span<const SlotPixel> slots(slot_pixels_.data(), slot_count_);
  for (const SlotPixel& slot : slots) {
    std::uint8_t& touched = cell_touched_[slot.grid_cell];
    if (touched == 0) {
      touched = 1;
      touched_cells_.push_back(slot.grid_cell);
    }
  }
  const auto pass = vector_ == Vector::kAvx512 ? grid_bests_avx512
                    : vector_ == Vector::kAvx2 ? grid_bests_avx2
                                               : grid_bests_portable;
  pass(slots, slot_weights_.data(), row_stride_, grid_.data());
}

void FrequencyMaps::find_maxima() {
  // Only the grid cells' strongest pixels are ordered, a few hundred at most, where ordering
  // every touched pixel cost more than all the rest of the pipeline. Each is ranked by its
  // cell's weight, up to cell_support_peaks times its own, as one integer key, strongest first
  // and ties to the lower pixel: a weight is a sum of positive floats, whose bits order as the
  // floats do. Cells of no weight in a map, or lighter than min_weight (where the search
  // stops), are dropped without a branch: each map's heap holds only those that can be taken.
  // Cell by cell, every map at once: a cell's targets lie side by side.
  const std::size_t cells = touched_cells_.size();
  strongest_.resize(targets_ * cells);
  strongest_count_.assign(targets_, 0);
  const auto peak_support = static_cast<float>(config_.cell_support_peaks);
  for (const std::uint32_t cell : touched_cells_) {
    const std::uint32_t* const peaks = grid_.data() + std::size_t{cell} * 3 * row_stride_;
    const std::uint32_t* const pixels = peaks + row_stride_;
    const std::uint32_t* const sums = peaks + 2 * row_stride_;
    for (std::size_t target = 0; target < targets_; ++target) {
      const float support = std::min(std::bit_cast<float>(sums[target]),
                                     peak_support * std::bit_cast<float>(peaks[target]));
      std::size_t& count = strongest_count_[target];
      strongest_[target * cells + count] =
          std::uint64_t{std::bit_cast<std::uint32_t>(support)} << 32 |
          (std::numeric_limits<std::uint32_t>::max() - pixels[target]);
      count += support > 0.0f && static_cast<double>(support) >= min_weight_[target] ? 1u : 0u;
    }
  }
  for (std::size_t target = 0; target < targets_; ++target)
    take_candidates(target,
                    std::span(strongest_).subspan(target * cells, strongest_count_[target]));
}

void FrequencyMaps::gather_blob(long x, long y, long radius) {
  const long x_begin = std::max(0L, x - radius);
  const long x_end = std::min<long>(x + radius + 1, long(width_));
  const long y_begin = std::max(0L, y - radius);
  const long y_end = std::min<long>(y + radius + 1, long(height_));
  const auto most = static_cast<std::size_t>((x_end - x_begin) * (y_end - y_begin));
  if (blob_pixels_.size() < most) blob_pixels_.resize(most);  // grows to the largest blob once
  // Every pixel is written and only a weighted one kept, without a branch: whether a pixel
  // around a maximum is weighted is as good as random.
  const auto stride = static_cast<std::uint32_t>(row_stride_);
  std::size_t count = 0;
  for (long yy = y_begin; yy < y_end; ++yy) {
    const std::uint32_t* const slots =
        slot_of_pixel_.data() + static_cast<std::size_t>(yy) * width_;
    for (long xx = x_begin; xx < x_end; ++xx) {
      const std::uint32_t slot = slots[xx];
      blob_pixels_[count] = {(slot - 1) * stride, static_cast<float>(xx), static_cast<float>(yy)};
      count += slot != 0 ? 1u : 0u;
    }
  }
  blob_count_ = count;
}

FrequencyMaps::BlobSum FrequencyMaps::blob_sum(std::size_t target) const {
  BlobSum blob{0.0, 0.0, 0.0, 0.0, 0.0};
  for (const BlobPixel& p : gathered_blob()) {
    const double w = slot_weights_[p.row + target];
    blob.sum += w;
    blob.sum_x += w * p.x_px;
    blob.sum_y += w * p.y_px;
  }
  return blob;
}

void FrequencyMaps::add_blob_shape(std::size_t target, long x, long y, long radius,
                                   BlobSum& blob) const {
  blob.ring = 0.0;
  blob.peak = 0.0;
  const auto edge = static_cast<float>(radius);
  const auto fx = static_cast<float>(x);
  const auto fy = static_cast<float>(y);
  for (const BlobPixel& p : gathered_blob()) {
    const double w = slot_weights_[p.row + target];
    const bool on_ring = std::max(std::abs(p.x_px - fx), std::abs(p.y_px - fy)) == edge;
    blob.ring += on_ring ? w : 0.0;
    blob.peak = std::max(blob.peak, w);
  }
}

void FrequencyMaps::add_ring(std::size_t target, long x, long y, long radius, BlobSum& blob) const {
  blob.ring = 0.0;
  const auto add = [&](long xx, long yy) {
    if (xx < 0 || yy < 0 || xx >= long(width_) || yy >= long(height_)) return;
    const std::uint32_t slot =
        slot_of_pixel_[static_cast<std::size_t>(yy) * width_ + static_cast<std::size_t>(xx)];
    if (slot == 0) return;
    const double w = slot_weights_[(slot - 1) * row_stride_ + target];
    blob.sum += w;
    blob.sum_x += w * static_cast<double>(xx);
    blob.sum_y += w * static_cast<double>(yy);
    blob.ring += w;
    blob.peak = std::max(blob.peak, w);
  };
  for (long xx = x - radius; xx <= x + radius; ++xx) {
    add(xx, y - radius);
    add(xx, y + radius);
  }
  for (long yy = y - radius + 1; yy < y + radius; ++yy) {
    add(x - radius, yy);
    add(x + radius, yy);
  }
}

FrequencyMaps::BlobSum FrequencyMaps::refined_blob(std::size_t target, long& x, long& y,
                                                   long& radius, BlobSum blob) {
  // Where the floor was widened, a ring is lit at half the 3x3 mean around the strongest pixel.
  constexpr double kLitRingShareOfLevel = 0.5;
  constexpr int kMaxMoves = 6;
  radius = config_.centroid_radius_px;
  const long max_radius = config_.max_centroid_radius_px;
  add_blob_shape(target, x, y, radius, blob);
  for (int move = 0; blob.sum > 0.0; ++move) {
    // Grown ring by ring while the outermost is lit, then centred on the centroid again.
    while (radius > 0 && radius < max_radius) {
      // Intervals spread wider than the floor weigh an LED's pixels unevenly (one can gather
      // twice its neighbours' weight), and a ring inside a large spot then falls short of
      // half the strongest: the 3x3 around it is the spot's level instead. Not otherwise: a
      // small LED's halo (a propeller disc its map weighs through the missed-edge alias)
      // would pass half of that mean, and the blob would grow into it.
      const bool uneven =
          period_floor_us_ > std::max(config_.min_period_sigma_us, rounding_sigma_us());
      const double threshold = uneven
                                   ? kLitRingShareOfLevel * level_around_peak(target, x, y, radius)
                                   : config_.lit_ring_share * blob.peak;
      if (!(blob.ring > threshold * 8.0 * static_cast<double>(radius))) break;
      add_ring(target, x, y, ++radius, blob);
    }
    const long cx = std::lround(blob.sum_x / blob.sum);
    const long cy = std::lround(blob.sum_y / blob.sum);
    if ((cx == x && cy == y) || move == kMaxMoves) break;
    x = cx;
    y = cy;
    gather_blob(x, y, radius);
    blob = blob_sum(target);
    add_blob_shape(target, x, y, radius, blob);
  }
  return blob;
}

std::pair<double, double> FrequencyMaps::subpixel_centroid(std::size_t target, long x, long y,
                                                           long radius, const BlobSum& blob) {
  double u = blob.sum_x / blob.sum;
  double v = blob.sum_y / blob.sum;
  // A blob that did not grow holds the whole of a small LED's spot: nothing to move.
  if (config_.subpixel_centring_steps == 0 || radius == config_.centroid_radius_px) return {u, v};
  // The window moved by less than a pixel covers at most one more pixel each side.
  gather_blob(x, y, radius + 1);
  const double half = static_cast<double>(radius) + 0.5;
  // The share of pixel [c - 0.5, c + 0.5] inside the window [centre - half, centre + half].
  const auto covered = [half](double c, double centre) {
    return std::clamp(std::min(c + 0.5, centre + half) - std::max(c - 0.5, centre - half), 0.0,
                      1.0);
  };
  for (int step = 0; step < config_.subpixel_centring_steps; ++step) {
    double sum = 0.0;
    double sum_x = 0.0;
    double sum_y = 0.0;
    for (const BlobPixel& p : gathered_blob()) {
      const double w = static_cast<double>(slot_weights_[p.row + target]) * covered(p.x_px, u) *
                       covered(p.y_px, v);
      sum += w;
      sum_x += w * p.x_px;
      sum_y += w * p.y_px;
    }
    if (!(sum > 0.0)) break;
    u = sum_x / sum;
    v = sum_y / sum;
  }
  return {u, v};
}

double FrequencyMaps::level_around_peak(std::size_t target, long x, long y, long radius) const {
  const auto weight = [&](long xx, long yy) {
    const bool inside = xx >= 0 && yy >= 0 && xx < long(width_) && yy < long(height_);
    return inside
               ? static_cast<double>(weight_at(
                     static_cast<std::size_t>(yy) * width_ + static_cast<std::size_t>(xx), target))
               : 0.0;
  };
  long peak_x = x;
  long peak_y = y;
  double peak = -1.0;
  for (long yy = y - radius; yy <= y + radius; ++yy)
    for (long xx = x - radius; xx <= x + radius; ++xx)
      if (weight(xx, yy) > peak) {
        peak = weight(xx, yy);
        peak_x = xx;
        peak_y = yy;
      }
  double sum = 0.0;
  for (long yy = peak_y - 1; yy <= peak_y + 1; ++yy)
    for (long xx = peak_x - 1; xx <= peak_x + 1; ++xx) sum += weight(xx, yy);
  return sum / 9.0;
}

bool FrequencyMaps::is_rivals_led(std::size_t target, double weight) const {
  return std::any_of(rivals_[target].begin(), rivals_[target].end(), [&](std::uint32_t rival) {
    double sum = 0.0;
    for (const BlobPixel& p : gathered_blob()) sum += slot_weights_[p.row + rival];
    return sum > weight;
  });
}

void FrequencyMaps::take_candidates(std::size_t target, std::span<std::uint64_t> strongest) {
  const double min_separation2 = config_.min_separation_px * config_.min_separation_px;
  const std::size_t first_candidate = candidates_.size();
  const auto wanted = static_cast<std::size_t>(config_.maxima_per_frequency);
  rival_blobs_.clear();
  const auto near_any = [&](long x, long y) {
    const auto near = [&](double u, double v) {
      const double dx = u - static_cast<double>(x);
      const double dy = v - static_cast<double>(y);
      return dx * dx + dy * dy < min_separation2;
    };
    for (std::size_t c = first_candidate; c < candidates_.size(); ++c)
      if (near(candidates_[c].u_px, candidates_[c].v_px)) return true;
    for (const auto& [u, v] : rival_blobs_)
      if (near(u, v)) return true;
    return false;
  };
  // Strongest first: a heap, as only the first few are looked at.
  std::make_heap(strongest.begin(), strongest.end());
  for (auto heap_end = strongest.end(); heap_end != strongest.begin(); --heap_end) {
    if (candidates_.size() - first_candidate >= wanted) return;
    std::pop_heap(strongest.begin(), heap_end);
    // The rest are lighter still. A blob may weigh more than its cell, being in up to four,
    // but its strongest pixel's cell holds most of a compact one.
    const auto support = std::bit_cast<float>(static_cast<std::uint32_t>(*(heap_end - 1) >> 32));
    if (support < min_weight_[target]) return;
    const std::uint32_t pixel =
        std::numeric_limits<std::uint32_t>::max() - static_cast<std::uint32_t>(*(heap_end - 1));
    const auto x = static_cast<long>(pixel % width_);
    const auto y = static_cast<long>(pixel / width_);
    if (near_any(x, y)) continue;
    // Support and rivalry are judged on the blob of centroid_radius_px, the position on the
    // refined one: a grown blob also sums faint pixels that are no LED's.
    const long radius = config_.centroid_radius_px;
    gather_blob(x, y, radius);
    const BlobSum blob = blob_sum(target);
    if (blob.sum < min_weight_[target]) continue;
    if (config_.exclusive_rivals && is_rivals_led(target, blob.sum)) {
      rival_blobs_.emplace_back(blob.sum_x / blob.sum, blob.sum_y / blob.sum);
      continue;
    }
    long centre_x = x;
    long centre_y = y;
    long refined_radius = radius;
    const BlobSum refined = refined_blob(target, centre_x, centre_y, refined_radius, blob);
    const auto [u_px, v_px] =
        subpixel_centroid(target, centre_x, centre_y, refined_radius, refined);
    candidates_.push_back({newest_us_, target, u_px, v_px, blob.sum});
  }
}

}  // namespace evmocap::markers
