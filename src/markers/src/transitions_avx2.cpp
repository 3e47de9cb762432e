#include <array>
#include <evmocap/markers/transitions.hpp>

#if defined(__x86_64__) && defined(__GNUC__)
#define EVMOCAP_DETECTOR_AVX2 1
#include <immintrin.h>
#else
#define EVMOCAP_DETECTOR_AVX2 0
#endif

namespace evmocap::markers::detail {

#if EVMOCAP_DETECTOR_AVX2

bool detector_avx2_available() {
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0 && __builtin_cpu_supports("popcnt") != 0;
  }();
  return available;
}

namespace {

#define EVMOCAP_AVX2 __attribute__((target("avx2,popcnt")))

/// Per mask of 4 records (64 bits each), the dwords that pack the marked ones to the front.
constexpr std::array<std::array<std::uint32_t, 8>, 16> kPackFour = [] {
  std::array<std::array<std::uint32_t, 8>, 16> table{};
  for (std::uint32_t mask = 0; mask < 16; ++mask) {
    std::uint32_t to = 0;
    for (std::uint32_t record = 0; record < 4; ++record)
      if ((mask >> record & 1u) != 0) {
        table[mask][to++] = 2 * record;
        table[mask][to++] = 2 * record + 1;
      }
  }
  return table;
}();

/// Writes the records of `records` (4 of 64 bits) that `mask` marks to `to`, packed; the 4
/// slots of `to` may all be written. @return how many were marked.
EVMOCAP_AVX2 inline std::size_t pack_four(__m256i records, unsigned mask, void* to) {
  const __m256i order =
      _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kPackFour[mask].data()));
  _mm256_storeu_si256(static_cast<__m256i*>(to), _mm256_permutevar8x32_epi32(records, order));
  return static_cast<std::size_t>(__builtin_popcount(mask));
}

/// The 8 lanes of `v` turned by `by`: lane k holds lane (k + by) mod 8.
EVMOCAP_AVX2 inline __m256i rotated(__m256i v, int by) {
  return _mm256_permutevar8x32_epi32(
      v, _mm256_setr_epi32(by & 7, (by + 1) & 7, (by + 2) & 7, (by + 3) & 7, (by + 4) & 7,
                           (by + 5) & 7, (by + 6) & 7, (by + 7) & 7));
}

}  // namespace

// The scalar TransitionDetector::step() for 8 events at once; its comments say why each step.
// AVX2 has no scatter: the states and times go back one by one, from the stack.
EVMOCAP_AVX2 std::pair<std::size_t, std::size_t> detect_kept_avx2(
    const Event* events, std::size_t n, std::int64_t end_us, std::uint32_t width,
    std::uint32_t* state, std::uint32_t* times, const std::uint32_t* keep, std::uint32_t keep_size,
    void* out) {
  static_assert(sizeof(Event) == 16 && sizeof(TransitionDetector::PixelInterval) == 8);
  auto* const records = static_cast<TransitionDetector::PixelInterval*>(out);
  const __m256i zero = _mm256_setzero_si256();
  const __m256i one = _mm256_set1_epi32(1);
  const __m256i last_mask = _mm256_set1_epi32(3);
  const __m256i seen_rise = _mm256_set1_epi32(4);
  const __m256i seen_fall = _mm256_set1_epi32(8);
  const __m256i low_byte = _mm256_set1_epi32(0xff);
  const __m256i on = _mm256_set1_epi32(kOn);
  const __m256i last_kept = _mm256_set1_epi32(static_cast<int>(keep_size - 1));
  const __m256i row_multipliers = _mm256_set1_epi32(static_cast<int>(1u | (width << 16)));
  // The transposes below leave events in the order 0 2 4 6 1 3 5 7; this puts them back.
  const __m256i event_order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  alignas(32) std::array<std::uint32_t, 8> pixels;
  alignas(32) std::array<std::uint32_t, 8> new_states;
  alignas(32) std::array<std::uint32_t, 8> time_indexes;
  alignas(32) std::array<std::uint32_t, 8> new_times;
  std::size_t count = 0;
  std::size_t i = 0;
  for (; i < n && events[i + 7].t_us < end_us; i += 8) {
    const auto* const group = reinterpret_cast<const __m256i*>(events + i);
    const __m256i a = _mm256_loadu_si256(group);  // events 0 and 1
    const __m256i b = _mm256_loadu_si256(group + 1);
    const __m256i c = _mm256_loadu_si256(group + 2);
    const __m256i d = _mm256_loadu_si256(group + 3);
    // Each 128-bit lane a 4x4 transpose of dwords: t_us low, t_us high, x | y << 16, polarity.
    const __m256i ab_low = _mm256_unpacklo_epi32(a, b);
    const __m256i ab_high = _mm256_unpackhi_epi32(a, b);
    const __m256i cd_low = _mm256_unpacklo_epi32(c, d);
    const __m256i cd_high = _mm256_unpackhi_epi32(c, d);
    const __m256i now =
        _mm256_permutevar8x32_epi32(_mm256_unpacklo_epi64(ab_low, cd_low), event_order);
    const __m256i xy =
        _mm256_permutevar8x32_epi32(_mm256_unpacklo_epi64(ab_high, cd_high), event_order);
    const __m256i polarity = _mm256_and_si256(
        _mm256_permutevar8x32_epi32(_mm256_unpackhi_epi64(ab_high, cd_high), event_order),
        low_byte);
    const __m256i pixel = _mm256_madd_epi16(xy, row_multipliers);  // x + y * width
    // A pixel twice: every pair of the 8 is 1 to 4 apart, one way round or the other.
    const __m256i twice =
        _mm256_or_si256(_mm256_or_si256(_mm256_cmpeq_epi32(pixel, rotated(pixel, 1)),
                                        _mm256_cmpeq_epi32(pixel, rotated(pixel, 2))),
                        _mm256_or_si256(_mm256_cmpeq_epi32(pixel, rotated(pixel, 3)),
                                        _mm256_cmpeq_epi32(pixel, rotated(pixel, 4))));
    if (_mm256_testz_si256(twice, twice) == 0) break;
    const __m256i pixel_state =
        _mm256_i32gather_epi32(reinterpret_cast<const int*>(state), pixel, 4);
    const __m256i rising = _mm256_cmpeq_epi32(polarity, on);  // all ones or zero
    const __m256i code = _mm256_sub_epi32(one, rising);       // kLastOff or kLastOn
    const __m256i last_polarity = _mm256_and_si256(pixel_state, last_mask);
    const __m256i transition =
        _mm256_andnot_si256(_mm256_or_si256(_mm256_cmpeq_epi32(last_polarity, code),
                                            _mm256_cmpeq_epi32(last_polarity, zero)),
                            _mm256_set1_epi32(-1));
    const __m256i seen_bit = _mm256_blendv_epi8(seen_fall, seen_rise, rising);
    // times[2 pixel + kind], kind 0 for a rise, 1 for a fall
    const __m256i time_index =
        _mm256_add_epi32(_mm256_add_epi32(pixel, pixel), _mm256_add_epi32(one, rising));
    const __m256i previous =
        _mm256_i32gather_epi32(reinterpret_cast<const int*>(times), time_index, 4);
    const __m256i seen = _mm256_cmpeq_epi32(_mm256_and_si256(pixel_state, seen_bit), seen_bit);
    const __m256i new_state =
        _mm256_or_si256(_mm256_or_si256(_mm256_andnot_si256(last_mask, pixel_state), code),
                        _mm256_and_si256(transition, seen_bit));
    _mm256_store_si256(reinterpret_cast<__m256i*>(pixels.data()), pixel);
    _mm256_store_si256(reinterpret_cast<__m256i*>(new_states.data()), new_state);
    _mm256_store_si256(reinterpret_cast<__m256i*>(time_indexes.data()), time_index);
    _mm256_store_si256(reinterpret_cast<__m256i*>(new_times.data()),
                       _mm256_blendv_epi8(previous, now, transition));
    for (std::size_t k = 0; k < 8; ++k) {
      state[pixels[k]] = new_states[k];
      times[time_indexes[k]] = new_times[k];
    }
    const __m256i interval = _mm256_and_si256(_mm256_sub_epi32(now, previous), seen);
    const __m256i within = _mm256_cmpeq_epi32(_mm256_min_epu32(interval, last_kept), interval);
    const __m256i index = _mm256_and_si256(interval, within);
    const __m256i kept = _mm256_i32gather_epi32(reinterpret_cast<const int*>(keep), index, 4);
    const auto taken = static_cast<unsigned>(_mm256_movemask_ps(
        _mm256_castsi256_ps(_mm256_andnot_si256(_mm256_cmpeq_epi32(kept, zero), transition))));
    // Records {x, y, index} in event order, the kept ones packed to the front.
    const __m256i low = _mm256_unpacklo_epi32(xy, index);   // records 0 1 | 4 5
    const __m256i high = _mm256_unpackhi_epi32(xy, index);  // records 2 3 | 6 7
    count += pack_four(_mm256_permute2x128_si256(low, high, 0x20), taken & 15u, records + count);
    count += pack_four(_mm256_permute2x128_si256(low, high, 0x31), taken >> 4, records + count);
  }
  return {i, count};
}

#undef EVMOCAP_AVX2

#else

bool detector_avx2_available() {
  return false;
}

std::pair<std::size_t, std::size_t> detect_kept_avx2(const Event*, std::size_t, std::int64_t,
                                                     std::uint32_t, std::uint32_t*, std::uint32_t*,
                                                     const std::uint32_t*, std::uint32_t, void*) {
  return {0, 0};
}

#endif

}  // namespace evmocap::markers::detail
