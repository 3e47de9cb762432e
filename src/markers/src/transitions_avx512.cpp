#include <evmocap/markers/transitions.hpp>

#if defined(__x86_64__) && defined(__GNUC__)
#define EVMOCAP_DETECTOR_AVX512 1
#include <immintrin.h>
#else
#define EVMOCAP_DETECTOR_AVX512 0
#endif

namespace evmocap::markers::detail {

#if EVMOCAP_DETECTOR_AVX512

// GCC 12's AVX-512 headers start gathers and casts from _mm512_undefined_*(), which it then
// reports as maybe uninitialised (a known false positive; Clang has no such warning).
#if !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

bool detector_avx512_available() {
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512cd") != 0 &&
           __builtin_cpu_supports("avx512bw") != 0;
  }();
  return available;
}

namespace {

#define EVMOCAP_AVX512 __attribute__((target("avx512f,avx512cd,avx512bw")))

/// One 32-bit field (at dword `f` of the 16-byte Event) of 16 events held in four registers.
EVMOCAP_AVX512 inline __m512i event_field(__m512i a, __m512i b, __m512i c, __m512i d, int f) {
  const __m512i index =
      _mm512_add_epi32(_mm512_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28, 0, 4, 8, 12, 16, 20, 24, 28),
                       _mm512_set1_epi32(f));
  const __m512i ab = _mm512_permutex2var_epi32(a, index, b);  // events 0-7 in the low half
  const __m512i cd = _mm512_permutex2var_epi32(c, index, d);  // events 8-15 in its low half
  return _mm512_inserti64x4(ab, _mm512_castsi512_si256(cd), 1);
}

}  // namespace

// The scalar TransitionDetector::step() for 16 events at once; its comments say why each step.
EVMOCAP_AVX512 std::pair<std::size_t, std::size_t> detect_kept_avx512(
    const Event* events, std::size_t n, std::int64_t end_us, std::uint32_t width,
    std::uint32_t* state, std::uint32_t* times, const std::uint32_t* keep, std::uint32_t keep_size,
    void* out) {
  static_assert(sizeof(Event) == 16 && sizeof(TransitionDetector::PixelInterval) == 8);
  auto* const records = static_cast<TransitionDetector::PixelInterval*>(out);
  const __m512i one = _mm512_set1_epi32(1);
  const __m512i last_mask = _mm512_set1_epi32(3);
  const __m512i seen_rise = _mm512_set1_epi32(4);
  const __m512i seen_fall = _mm512_set1_epi32(8);
  const __m512i low_byte = _mm512_set1_epi32(0xff);
  const __m512i keep_end = _mm512_set1_epi32(static_cast<int>(keep_size));
  const __m512i row_multipliers = _mm512_set1_epi32(static_cast<int>(1u | (width << 16)));
  const __m512i first_half =
      _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
  const __m512i second_half =
      _mm512_setr_epi32(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
  std::size_t count = 0;
  std::size_t i = 0;
  for (; i < n && events[i + 15].t_us < end_us; i += 16) {
    const auto* const group = reinterpret_cast<const __m512i*>(events + i);
    const __m512i a = _mm512_loadu_si512(group);
    const __m512i b = _mm512_loadu_si512(group + 1);
    const __m512i c = _mm512_loadu_si512(group + 2);
    const __m512i d = _mm512_loadu_si512(group + 3);
    const __m512i now = event_field(a, b, c, d, 0);  // the low 32 bits of t_us
    const __m512i xy = event_field(a, b, c, d, 2);   // x | y << 16
    const __m512i polarity = _mm512_and_si512(event_field(a, b, c, d, 3), low_byte);
    const __m512i pixel = _mm512_madd_epi16(xy, row_multipliers);  // x + y * width
    const __m512i conflicts = _mm512_conflict_epi32(pixel);
    if (_mm512_test_epi32_mask(conflicts, conflicts) != 0) break;  // a pixel twice
    const __m512i pixel_state = _mm512_i32gather_epi32(pixel, state, 4);
    const __mmask16 rising = _mm512_cmpeq_epi32_mask(polarity, _mm512_set1_epi32(kOn));
    const __m512i code = _mm512_mask_add_epi32(one, rising, one, one);  // kLastOff or kLastOn
    const __m512i last_polarity = _mm512_and_si512(pixel_state, last_mask);
    const __mmask16 transition = _mm512_cmpneq_epi32_mask(last_polarity, code) &
                                 _mm512_test_epi32_mask(last_polarity, last_polarity);
    const __m512i seen_bit = _mm512_mask_blend_epi32(rising, seen_fall, seen_rise);
    // times[2 pixel + kind], kind 0 for a rise, 1 for a fall
    const __m512i time_index = _mm512_mask_add_epi32(_mm512_add_epi32(pixel, pixel), ~rising,
                                                     _mm512_add_epi32(pixel, pixel), one);
    const __m512i previous = _mm512_i32gather_epi32(time_index, times, 4);
    const __mmask16 seen = _mm512_test_epi32_mask(pixel_state, seen_bit);
    _mm512_mask_i32scatter_epi32(times, transition, time_index, now, 4);
    const __m512i new_state =
        _mm512_or_si512(_mm512_or_si512(_mm512_andnot_si512(last_mask, pixel_state), code),
                        _mm512_maskz_mov_epi32(transition, seen_bit));
    _mm512_mask_i32scatter_epi32(state, _mm512_cmpneq_epi32_mask(new_state, pixel_state), pixel,
                                 new_state, 4);
    const __m512i interval = _mm512_maskz_sub_epi32(seen, now, previous);
    const __m512i index =
        _mm512_maskz_mov_epi32(_mm512_cmplt_epu32_mask(interval, keep_end), interval);
    const __m512i kept = _mm512_i32gather_epi32(index, keep, 4);
    const __mmask16 taken = transition & _mm512_test_epi32_mask(kept, kept);
    // Records {x, y, index} in event order, the kept ones packed to the front.
    const __m512i low = _mm512_permutex2var_epi32(xy, first_half, index);
    const __m512i high = _mm512_permutex2var_epi32(xy, second_half, index);
    const auto low_taken = static_cast<__mmask8>(taken & 0xff);
    const auto high_taken = static_cast<__mmask8>(taken >> 8);
    _mm512_storeu_si512(records + count, _mm512_maskz_compress_epi64(low_taken, low));
    count += static_cast<std::size_t>(__builtin_popcount(low_taken));
    _mm512_storeu_si512(records + count, _mm512_maskz_compress_epi64(high_taken, high));
    count += static_cast<std::size_t>(__builtin_popcount(high_taken));
  }
  return {i, count};
}

#undef EVMOCAP_AVX512
#if !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#else

bool detector_avx512_available() {
  return false;
}

std::pair<std::size_t, std::size_t> detect_kept_avx512(const Event*, std::size_t, std::int64_t,
                                                       std::uint32_t, std::uint32_t*,
                                                       std::uint32_t*, const std::uint32_t*,
                                                       std::uint32_t, void*) {
  return {0, 0};
}

#endif

}  // namespace evmocap::markers::detail
