#pragma once

/// @file
/// @brief Steps two to four of the thesis pipeline: each transition's interval is weighted
/// against every target LED frequency (a Gaussian, thesis: sigma = 30 Hz), the weights
/// accumulate per pixel in one map per frequency over a window, and at the end of each window
/// the strongest local maxima of each map become LED candidates.
///
/// Beyond the thesis: the weighting is done on the period (a Gaussian in frequency, mapped to
/// the interval domain), a missed edge (an interval of two periods) still counts with a lower
/// weight, and each candidate's position is the weighted centroid of the blob around its
/// maximum rather than the maximum pixel, which removes the thesis' oscillation between the
/// pixels of one LED's blob.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/markers/blink_codes.hpp>
#include <evmocap/markers/transitions.hpp>
#include <optional>
#include <span>
#include <tuple>
#include <utility>
#include <vector>

namespace evmocap::markers {

namespace detail {
/// A row of the maps: its pixel and the grid cell the pixel is in.
struct SlotPixel {
  std::uint32_t pixel;
  std::uint32_t grid_cell;
};
}  // namespace detail

/// @brief Settings of the frequency weighting and the maxima search.
struct FrequencyMapConfig {
  double sigma_hz{30.0};     ///< thesis: 30 Hz
  double window_us{1000.0};  ///< weights accumulate over this window (thesis: 10 ms; the
                             ///< IROS 2013 paper about one blink period)
  double alias_weight{0.5};  ///< weight of an interval of two periods (a missed edge)
  /// The events' clock tick. An interval between two rounded times is off by up to a tick
  /// either way (a triangular error, sigma tick / sqrt(6)): no target's period tolerance is
  /// narrower than that. Sensors tick in 1 us; a generator that renders frames may not.
  double timestamp_resolution_us{1.0};
  /// The least period tolerance, where the nearest other target's period is at least twice
  /// this far (half that distance otherwise). An event's latency spreads intervals by several
  /// to tens of µs, where sigma_hz at kHz frequencies allows a few (30 Hz at 2.8 kHz: 3.8 µs),
  /// and an LED's pixels then weigh at random. 0: sigma_hz alone.
  double min_period_sigma_us{20.0};
  /// Measure how widely the stream's own latency spreads an LED's intervals (at the pixels of
  /// the LEDs the tracker reports, see FrequencyMaps::watch_leds), and widen the floor to it,
  /// up to max_period_sigma_us: a sensor's latency spread is not known in advance.
  bool measure_interval_spread{true};
  double max_period_sigma_us{80.0};  ///< the most the measured spread widens the floor to
  int maxima_per_frequency{3};       ///< thesis: 3
  double min_separation_px{15.0};    ///< between maxima of one map (thesis: 15 px)
  /// Support a maximum needs to be a candidate. For a target below 1.5 transitions a pixel a
  /// window (2 f window_us), that many instead, at least 0.9, where f >= 10 sigma_hz.
  double min_weight{1.5};
  /// Maxima are looked at in the order of their grid cell's weight, counted up to this many
  /// times their own (the thesis: their own). A lone hot pixel's two lucky intervals then rank
  /// below an LED's blob of weaker pixels, and a broad faint area (a propeller disc) below a
  /// compact LED; ranked by their own weight, hot pixels ended the search before the LED.
  double cell_support_peaks{4.0};
  int centroid_radius_px{2};  ///< blob around a maximum used for the sub-pixel position
  /// A blob whose outermost ring is still lit (a large or defocused LED spot) grows, and is
  /// centred again on its centroid, up to this radius.
  int max_centroid_radius_px{6};
  /// The ring is lit when it weighs on average at least this share of the blob's strongest
  /// pixel (or, where the measured spread widened the floor, half the 3x3 mean around it). Below
  /// half: a Gaussian spot's ring at half its peak is still well inside it.
  double lit_ring_share{0.45};
  /// A blob that grew (a large spot) then moves its window this many times onto its own
  /// centroid by fractions of a pixel, the edge pixels weighed by how much of each it covers: a
  /// window centred on a whole pixel, up to half a pixel off the spot's centre, pulls the
  /// centroid towards itself. 0: the centroid of the window on whole pixels.
  int subpixel_centring_steps{1};
  /// A blob that a rival frequency's map weighs more is the rival's LED, no candidate of this
  /// map (an LED out of view would otherwise take its neighbour's). Rivals are frequencies
  /// whose LEDs' intervals both maps weigh: a neighbour within a few sigma, or the half
  /// frequency through the missed-edge alias.
  bool exclusive_rivals{true};
  double code_tolerance{BlinkCodeDecoder::kToleranceDefault};  ///< carrier periods
};

/// @brief LEDs identified by blink codes on one shared carrier (see BlinkCodeDecoder).
struct BlinkCodes {
  double carrier_hz{0.0};
  std::vector<std::vector<bool>> codes;
};

/// @brief An LED candidate: a local maximum of one frequency's weight map.
struct Candidate {
  std::int64_t t_us;   ///< time of the newest event of the window it was found in
  std::size_t target;  ///< index into the target frequencies
  double u_px;         ///< weighted centroid of the blob
  double v_px;
  double weight;  ///< summed weight of the blob
};

/// @brief One weight map per target (each LED frequency, then each blink code) over flat
/// per-pixel arrays; allocation-free per event once warmed up.
class FrequencyMaps {
 public:
  /// @param frequencies_hz the LED frequencies looked for, each > 0 (targets 0 to n-1).
  /// @param codes blink codes looked for besides (targets n and up): a transition that completes
  /// a code's cycle weighs 1 in its map.
  /// @throws ConfigError on bad settings, no target, or a frequency that a code's intervals
  /// would feed.
  FrequencyMaps(SensorGeometry geometry, std::vector<double> frequencies_hz,
                FrequencyMapConfig config = {}, BlinkCodes codes = {});

  /// The weight table is kept dense, a row of every target per interval, up to this size (a
  /// share of a core's L2 cache); a larger one (LEDs below a few hundred hertz) stays sparse.
  static constexpr std::size_t kDenseTableBytesMax = std::size_t{512} << 10;
  /// Whether this set of targets uses the dense table.
  [[nodiscard]] bool dense_table() const { return !dense_table_.empty(); }

  [[nodiscard]] const FrequencyMapConfig& config() const { return config_; }
  /// Changes FrequencyMapConfig::timestamp_resolution_us between two add() calls: the weight
  /// table is built again. @throws ConfigError unless > 0.
  void set_timestamp_resolution_us(double resolution_us);
  /// A target's period tolerance (one sigma), us.
  [[nodiscard]] double period_sigma_us(std::size_t target) const {
    return period_sigma_us_.at(target);
  }
  [[nodiscard]] const std::vector<double>& frequencies_hz() const { return frequencies_hz_; }

  /// @brief An LED the tracker reports, whose pixels' intervals measure the stream's spread.
  struct WatchedLed {
    std::size_t target;
    double u_px;
    double v_px;
  };
  /// Watches the 3x3 pixels around each of `leds` (replacing those watched before) for the
  /// intervals of their targets, while measure_interval_spread is on. Between two add() calls,
  /// or from add()'s on_window.
  void watch_leds(std::span<const WatchedLed> leds);
  /// The spread measured so far (the standard deviation of an LED's intervals about its
  /// period), us; 0 before enough intervals were watched.
  [[nodiscard]] double interval_spread_us() const { return interval_spread_us_; }
  /// The floor in use: min_period_sigma_us, widened to the measured spread.
  [[nodiscard]] double period_floor_us() const { return period_floor_us_; }

  /// @brief Feeds time-ordered events; at each window end calls
  /// on_window(std::int64_t newest_event_us, std::span<const Candidate>) with the time of the
  /// window's newest event and its candidates (maybe none).
  template <class OnWindow>
  void add(EventSpan events, OnWindow&& on_window) {
    if (events.empty()) return;
    if (!started_) {
      window_end_us_ = events.front().t_us + window_us_;
      newest_us_ = events.front().t_us;
      started_ = true;
    }
    while (!events.empty()) {
      if (events.front().t_us >= window_end_us_) {
        close_window();
        on_window(newest_us_, std::span<const Candidate>(candidates_));
        window_end_us_ += window_us_;
        continue;
      }
      // The events before the window's end go through one tight loop.
      std::size_t consumed = 0;
      if (codes_) {
        std::size_t count = 0;
        std::tie(consumed, count) = transitions_.detect_before(events, window_end_us_, found_);
        weigh(count);
      } else {
        std::size_t count = 0;
        std::tie(consumed, count) =
            transitions_.detect_kept_before(events, window_end_us_, interval_weighed_, near_);
        if (!watched_pixels_.empty()) [[unlikely]]
          watch_intervals(std::span(near_).first(count));
        reserve_rows(count + 1);  // row_of() writes one past
        weigh_near(count);
      }
      newest_us_ = events[consumed - 1].t_us;
      events = events.subspan(consumed);
    }
  }

  /// @return the weight of a pixel in one map (in the window being accumulated).
  [[nodiscard]] float weight(std::size_t target, std::uint16_t x, std::uint16_t y) const {
    return weight_at(static_cast<std::size_t>(y) * width_ + x, target);
  }

 private:
  /// Adds the weights of found_[0, count) to the maps: those of blink codes, then through
  /// weigh_intervals() those of frequencies.
  void weigh(std::size_t count) {
    reserve_rows(count + 1);  // row_of() writes one past
    for (std::size_t k = 0; k < count; ++k) weigh_code(found_[k]);
    for (std::size_t k = 0; k < count; ++k)
      near_[k] = {found_[k].x, found_[k].y, static_cast<std::uint32_t>(found_[k].interval_us)};
    if (!watched_pixels_.empty()) [[unlikely]]
      watch_intervals(std::span(near_).first(count));
    weigh_intervals(count);
  }

  /// An interval's row in the weight table. 0 (the first of its kind) and one past the table
  /// take the empty entry of interval 0: a mask, not a select, which GCC makes a branch,
  /// mispredicted on noise.
  [[nodiscard]] std::size_t table_index(std::uint64_t interval_us) const {
    const std::size_t intervals = table_begin_.size() - 1;
    return interval_us & (std::uint64_t{0} - (interval_us < intervals));
  }

  /// Adds the weights of the transitions in near_[0, count) (their pixels and intervals) to the
  /// maps. Most intervals are near no target frequency (noise, edges): those are dropped
  /// without a branch first, moving the near ones to the front in place, as a branch on them
  /// would be mispredicted half the time. (Without blink codes the detector drops them itself.)
  void weigh_intervals(std::size_t count) {
    reserve_rows(count + 1);  // row_of() writes one past
    std::size_t near = 0;
    for (std::size_t k = 0; k < count; ++k) {
      const std::size_t index = table_index(near_[k].interval_us);
      near_[near] = {near_[k].x, near_[k].y, static_cast<std::uint32_t>(index)};
      near += table_begin_[index] != table_begin_[index + 1] ? 1u : 0u;
    }
    weigh_near(near);
  }

  /// Adds the weights of near_[0, count) to the maps. Only the pixel's row grows here; each grid
  /// cell's strongest pixel is found once, at the window's end.
  void weigh_near(std::size_t count);
  /// The same with the dense table, `Lanes` (a vector type) cells at a time; `Bits` is the
  /// unsigned vector of the same width.
  template <class Lanes, class Bits, std::size_t kStride>
  void weigh_near_dense(std::size_t count);
  template <class Lanes, class Bits>
  void weigh_near_dense_by_stride(std::size_t count);
  void weigh_near_dense_avx2(std::size_t count);
  void weigh_near_dense_avx512(std::size_t count);

  void weigh_code(const Transition& t) {
    const int code = codes_->decode(t);
    if (code < 0) return;
    cells_of(t.x, t.y)[frequency_targets_ + static_cast<std::size_t>(code)] += 1.0f;
  }

  /// Room for `more` new rows (one per transition of a batch): row_of() then checks none.
  void reserve_rows(std::size_t more) {
    if (slot_pixels_.size() < slot_count_ + more) slot_pixels_.resize(2 * (slot_count_ + more));
    if (slot_weights_.size() < slot_pixels_.size() * row_stride_)
      slot_weights_.resize(slot_pixels_.size() * row_stride_, 0.0f);
  }

  /// A pixel's row of cells and whether it is new in this window.
  struct Row {
    float* cells;
    std::uint32_t is_new;  ///< 1: its cells still hold an earlier window's weights
  };
  /// The members that give pixels their rows, copied into locals for a loop over many
  /// transitions: GCC would reload each member, and store the row count, after every store.
  struct RowAllocator {
    std::uint32_t* slot_of_pixel;
    detail::SlotPixel* slot_pixels;
    float* rows;
    std::size_t width;
    std::size_t stride;
    std::size_t grid_width;
    unsigned grid_shift;
    std::size_t slot_count;

    /// The pixel's row of cells, given one on its first weight in the window; without a
    /// branch, as whether a pixel already has one is as good as random and known only once its
    /// slot has come from memory. Rows are not cleared at the window's end: a new row's first
    /// weights replace what it holds instead of adding to it.
    [[gnu::always_inline]] Row row_of(std::uint16_t x, std::uint16_t y) {
      const std::size_t pixel = std::size_t{y} * width + x;
      const std::uint32_t old_slot = slot_of_pixel[pixel];
      const std::uint32_t is_new = old_slot == 0 ? 1u : 0u;
      // Any two pixels of one grid cell are closer than the separation, so a grid cell gives
      // at most one maximum per map: its strongest pixel.
      const std::size_t grid_cell =
          (std::size_t{y} >> grid_shift) * grid_width + (std::size_t{x} >> grid_shift);
      slot_pixels[slot_count] = {static_cast<std::uint32_t>(pixel),
                                 static_cast<std::uint32_t>(grid_cell)};
      slot_count += is_new;
      const std::uint32_t slot = is_new != 0 ? static_cast<std::uint32_t>(slot_count) : old_slot;
      slot_of_pixel[pixel] = slot;
      return {rows + std::size_t{slot - 1} * stride, is_new};
    }
  };
  /// Valid until reserve_rows(); hand its slot_count back to slot_count_ when done.
  RowAllocator row_allocator() {
    return {slot_of_pixel_.data(), slot_pixels_.data(), slot_weights_.data(), width_,
            row_stride_,           grid_width_,         grid_shift_,          slot_count_};
  }
  Row row_of(std::uint16_t x, std::uint16_t y) {
    RowAllocator rows = row_allocator();
    const Row row = rows.row_of(x, y);
    slot_count_ = rows.slot_count;
    return row;
  }
  /// row_of()'s cells, cleared if new: for the paths that add to a few cells only.
  float* cells_of(std::uint16_t x, std::uint16_t y) {
    const Row row = row_of(x, y);
    if (row.is_new != 0) std::fill_n(row.cells, row_stride_, 0.0f);
    return row.cells;
  }

  /// The weight of an interval for one target frequency: a Gaussian around its period, or
  /// (a missed edge) around twice its period, scaled by the alias weight.
  [[nodiscard]] double interval_weight(double interval_us, std::size_t target) const;
  [[nodiscard]] float weight_at(std::size_t pixel, std::size_t target) const {
    const std::uint32_t slot = slot_of_pixel_[pixel];
    return slot == 0 ? 0.0f : slot_weights_[(slot - 1) * row_stride_ + target];
  }
  /// Each frequency's period tolerance, from sigma_hz, min_period_sigma_us and the timestamp
  /// resolution.
  void set_period_tolerances();
  /// The sigma of the difference of two times each rounded to the clock's tick (a triangular
  /// error).
  [[nodiscard]] double rounding_sigma_us() const {
    return config_.timestamp_resolution_us / std::sqrt(6.0);
  }
  void build_table();
  /// Finds each touched grid cell's strongest pixel in every map.
  void find_grid_bests();
  /// Takes each map's candidates from the touched grid cells' strongest pixels.
  void find_maxima();
  /// Whether the gathered blob, of `weight` in the target's map, is a rival's LED.
  [[nodiscard]] bool is_rivals_led(std::size_t target, double weight) const;
  /// Takes candidates from the grid cells' strongest pixels (`strongest`, keys in a heap's
  /// order once made), strongest first.
  void take_candidates(std::size_t target, std::span<std::uint64_t> strongest);
  /// Gathers into gathered_blob() the weighted pixels of the square of `radius` around (x, y).
  void gather_blob(long x, long y, long radius);
  /// The summed weight of one target's map over the gathered blob, and its centroid's sums.
  struct BlobSum {
    double sum;
    double sum_x;
    double sum_y;
    double ring;  // over its outermost ring: see add_blob_shape
    double peak;  // the strongest pixel's weight: see add_blob_shape
  };
  /// The mean weight, in one target's map, of the 3x3 pixels around the strongest pixel of the
  /// square of `radius` about (x, y).
  [[nodiscard]] double level_around_peak(std::size_t target, long x, long y, long radius) const;
  [[nodiscard]] BlobSum blob_sum(std::size_t target) const;
  /// Sets the ring and peak of the blob gathered as the square of `radius` around (x, y).
  void add_blob_shape(std::size_t target, long x, long y, long radius, BlobSum& blob) const;
  /// The blob of a maximum at (x, y) in the target's map (`blob`, of centroid_radius_px,
  /// gathered), grown and centred again while its outermost ring is lit: on average at least
  /// lit_ring_share of its strongest pixel's weight, or where the measured latency spread has
  /// widened the floor, half the mean of the 3x3 around that pixel. Leaves (x, y) at its centre
  /// and `radius` at its size.
  [[nodiscard]] BlobSum refined_blob(std::size_t target, long& x, long& y, long& radius,
                                     BlobSum blob);
  /// The blob's centroid after moving its window of `radius` (centred on the whole pixel (x, y),
  /// `blob` its sums) by fractions of a pixel onto it
  /// (FrequencyMapConfig::subpixel_centring_steps).
  [[nodiscard]] std::pair<double, double> subpixel_centroid(std::size_t target, long x, long y,
                                                            long radius, const BlobSum& blob);
  /// Adds to `blob` the ring of `radius` around (x, y), which becomes its outermost.
  void add_ring(std::size_t target, long x, long y, long radius, BlobSum& blob) const;
  void close_window();
  /// Adds the intervals of watched pixels to their targets' spread sums (out of line: the
  /// loop it is called from stays small).
  void watch_intervals(std::span<const TransitionDetector::PixelInterval> transitions);
  /// Fits the spread to the sums so far, and sets the tolerances again if it moved the floor.
  void update_spread();

  FrequencyMapConfig config_;
  std::vector<double> frequencies_hz_;
  std::vector<double> periods_us_;
  std::vector<double> period_sigma_us_;
  std::vector<double> min_weight_;  // per target: config_.min_weight, less for slow LEDs
  std::size_t width_;
  std::size_t height_;
  std::size_t pixel_count_;
  std::int64_t window_us_;
  struct TableEntry {
    std::uint32_t target;
    float weight;
  };
  TransitionDetector transitions_;
  std::array<Transition, 512> found_{};  // transitions of a run of events, before weighing
  using NearTransition = TransitionDetector::PixelInterval;  // interval_us: a table index
  std::array<NearTransition, 512> near_{};                   // transitions near a target frequency
  std::size_t frequency_targets_;
  std::size_t targets_;
  std::size_t row_stride_;  // targets_ rounded up to whole vectors of kLanes
  static constexpr std::size_t kLanes = 4;
  /// The widest vectors of cells the CPU runs over a row: AVX-512 only for whole rows of 16,
  /// AVX2 with a last 4 at a time.
  enum class Vector { kPortable, kAvx2, kAvx512 };
  static Vector vector_for(std::size_t row_stride);
  Vector vector_;
  std::optional<BlinkCodeDecoder> codes_;
  // The maps hold only the pixels weighted in the window: a pixel's row of cells (one per
  // target, side by side) is allocated on its first weight, so the memory touched per event
  // is that of the active pixels, not of the sensor times the targets.
  std::vector<std::uint32_t> slot_of_pixel_;  // per pixel: its row + 1, 0: none this window
  using SlotPixel = detail::SlotPixel;
  std::vector<SlotPixel> slot_pixels_;  // per row: its pixel (slot_count_ of them in use)
  std::size_t slot_count_{0};
  std::vector<float> slot_weights_;              // rows of row_stride_ cells
  std::vector<std::uint32_t> table_begin_;       // per interval in us: its first entry in table_
  std::vector<std::uint32_t> interval_weighed_;  // per interval in us: 1 if it has an entry
  std::vector<TableEntry> table_;
  // The same weights, dense: per interval a row of row_stride_, added to a pixel's row whole
  // (no loop of varying length, whose end is mispredicted); empty when it would not fit in a
  // core's cache.
  std::vector<float> dense_table_;
  std::vector<std::vector<std::uint32_t>> rivals_;  // per target: targets that share intervals
  std::vector<std::uint32_t> touched_cells_;        // grid cells with a weighted pixel this window
  std::vector<std::uint8_t> cell_touched_;          // per grid cell: 1 if in touched_cells_
  std::vector<Candidate> candidates_;
  // Per map, per touched grid cell that can be taken: its strongest pixel, as support bits
  // << 32 | ~pixel (map k's at [k * touched cells, + strongest_count_[k])).
  std::vector<std::uint64_t> strongest_;
  std::vector<std::size_t> strongest_count_;
  std::vector<std::pair<double, double>> rival_blobs_;  // maxima found to be a rival's LED
  struct BlobPixel {
    std::uint32_t row;  // its row of cells in slot_weights_
    float x_px;
    float y_px;
  };
  std::vector<BlobPixel> blob_pixels_;  // room for the largest blob gathered
  std::size_t blob_count_{0};           // its first pixels: the weighted ones around a maximum
  [[nodiscard]] std::span<const BlobPixel> gathered_blob() const {
    return {blob_pixels_.data(), blob_count_};
  }
  unsigned grid_shift_{0};  // cell side 2^shift: at most the separation / sqrt(2)
  std::size_t grid_width_{1};
  // Per grid cell, at the window's end, three rows of row_stride_ words, one word per target:
  // its strongest pixel's weight (float bits), that pixel, and the weight of all its pixels.
  // One block per cell: three arrays, each a whole number of pages apart, made every load of the
  // pass wait on the last store 4 KiB away (store-to-load aliasing).
  std::vector<std::uint32_t> grid_;
  // The interval spread: per frequency target, how far its watched intervals may be from its
  // period to count (half the way to another's), and their count and summed distance.
  std::vector<std::uint8_t> watch_target_;     // per pixel: watched for this target + 1, 0: not
  std::vector<std::uint32_t> watched_pixels_;  // those set in watch_target_
  struct SpreadSums {
    double reach_us{0.0};
    double count{0.0};
    double distance_us{0.0};
  };
  std::vector<SpreadSums> spread_sums_;
  std::vector<std::size_t> by_reach_;  // update_spread()'s order of the targets
  std::uint64_t windows_closed_{0};
  std::uint64_t watched_windows_{0};
  double interval_spread_us_{0.0};
  double period_floor_us_{0.0};
  bool started_{false};
  std::int64_t window_end_us_{0};
  std::int64_t newest_us_{0};
};

}  // namespace evmocap::markers
