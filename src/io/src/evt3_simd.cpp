// The AVX-512 EVT 3.0 block decoder: 32 words per step.
//
// The 32 words of a block sit in one register. For every lane the row, TIME_HIGH and TIME_LOW
// in force are found from the last index of each word type at or before the lane (a per-lane
// leading-zero count of the type's bit mask) and gathered with vpermw; TIME_LOW resets where a
// TIME_HIGH changes value, as OpenEB decodes. Events are then emitted in word order: groups of
// 8 lanes without vector words by compressing (t, x|y|p) pairs out of registers, groups with
// vector words by a loop over their lanes.
//
// A block that holds anything else (reserved words, a counter loop, time stepping back, a pixel
// off the sensor, no time yet) is declined before anything is changed, and the scalar loop in
// evt_decoders.hpp decodes it: that loop defines the behaviour, and the tests check that both
// paths agree word for word.

#include <bit>
#include <cstring>

#include "detail/evt_decoders.hpp"

#if defined(__GNUC__) && !defined(__clang__)
// GCC 12's AVX-512 intrinsics warn about their own _mm512_undefined (GCC bug 105593).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#if defined(__x86_64__)
#include <immintrin.h>
#define EVMOCAP_SIMD_TARGET \
  __attribute__((target("avx512f,avx512bw,avx512vl,avx512cd,avx512dq,bmi,bmi2,lzcnt,popcnt")))
#endif

namespace evmocap::io::detail {

#if defined(__x86_64__)

bool evt3_simd_available() {
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512cd") &&
           __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("bmi2");
  }();
  return available;
}

namespace {

/// For each lane i, 1 + the index of the last set bit of `mask` at or before i, or 0 (u16 lanes).
EVMOCAP_SIMD_TARGET inline __m512i last_index(std::uint32_t mask) {
  const __m512i below_lo = _mm512_set_epi32(0xFFFF, 0x7FFF, 0x3FFF, 0x1FFF, 0xFFF, 0x7FF, 0x3FF,
                                            0x1FF, 0xFF, 0x7F, 0x3F, 0x1F, 0xF, 0x7, 0x3, 0x1);
  const __m512i below_hi = _mm512_set_epi32(-1, 0x7FFFFFFF, 0x3FFFFFFF, 0x1FFFFFFF, 0xFFFFFFF,
                                            0x7FFFFFF, 0x3FFFFFF, 0x1FFFFFF, 0xFFFFFF, 0x7FFFFF,
                                            0x3FFFFF, 0x1FFFFF, 0xFFFFF, 0x7FFFF, 0x3FFFF, 0x1FFFF);
  const __m512i m = _mm512_set1_epi32(static_cast<int>(mask));
  const __m512i n32 = _mm512_set1_epi32(32);
  const __m512i lo = _mm512_sub_epi32(n32, _mm512_lzcnt_epi32(_mm512_and_si512(m, below_lo)));
  const __m512i hi = _mm512_sub_epi32(n32, _mm512_lzcnt_epi32(_mm512_and_si512(m, below_hi)));
  return _mm512_inserti64x4(_mm512_castsi256_si512(_mm512_cvtepi32_epi16(lo)),
                            _mm512_cvtepi32_epi16(hi), 1);
}

/// Lane i gets x[i - 1]; lane 0 gets `first`.
EVMOCAP_SIMD_TARGET inline __m512i shift_one_lane(__m512i x, std::uint16_t first) {
  const __m512i previous =
      _mm512_set_epi16(30, 29, 28, 27, 26, 25, 24, 23, 22, 21, 20, 19, 18, 17, 16, 15, 14, 13, 12,
                       11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 0);
  return _mm512_mask_permutexvar_epi16(_mm512_set1_epi16(static_cast<short>(first)), ~1u, previous,
                                       x);
}

EVMOCAP_SIMD_TARGET inline __mmask32 type_mask(__m512i type, int value) {
  return _mm512_cmpeq_epi16_mask(type, _mm512_set1_epi16(static_cast<short>(value)));
}

EVMOCAP_SIMD_TARGET inline void store_pair(Event* out, std::int64_t t, std::uint64_t tail) {
  auto* bytes = reinterpret_cast<unsigned char*>(out);
  std::memcpy(bytes, &t, 8);
  std::memcpy(bytes + 8, &tail, 8);
}

}  // namespace

EVMOCAP_SIMD_TARGET bool Evt3Decoder::decode_block_simd(const std::uint8_t* words,
                                                        DecodeContext& ctx) {
  if (!have_time_ || t_us_ != high_part_us_ + time_low_) return false;  // no time yet, or clamped
  const __m512i v = _mm512_loadu_si512(words);
  const __m512i type = _mm512_srli_epi16(v, 12);
  const __mmask32 ky = type_mask(type, 0x0), kx = type_mask(type, 0x2);
  const __mmask32 kb = type_mask(type, 0x3), k12 = type_mask(type, 0x4), k8 = type_mask(type, 0x5);
  const __mmask32 kl = type_mask(type, 0x6), kh = type_mask(type, 0x8), kt = type_mask(type, 0xA);
  // CONTINUED_4, padding, IMU, OTHERS, CONTINUED_12: no state, nothing to emit.
  const __mmask32 kskip = type_mask(type, 0x7) | type_mask(type, 0x9) |
                          _mm512_cmpge_epu16_mask(type, _mm512_set1_epi16(0xD));
  if ((ky | kx | kb | k12 | k8 | kl | kh | kt | kskip) != 0xFFFFFFFFu) return false;  // reserved

  const __m512i zero = _mm512_setzero_si512();
  const __m512i one = _mm512_set1_epi16(1);
  const __m512i low12 = _mm512_and_si512(v, _mm512_set1_epi16(0xFFF));
  const __m512i low11 = _mm512_and_si512(v, _mm512_set1_epi16(0x7FF));
  const __m512i iy = last_index(ky), il = last_index(kl);
  const __m512i y = _mm512_mask_permutexvar_epi16(_mm512_set1_epi16(static_cast<short>(y_)),
                                                  _mm512_test_epi16_mask(iy, iy),
                                                  _mm512_sub_epi16(iy, one), low11);
  const __m512i carried_th = _mm512_set1_epi16(static_cast<short>(time_high_));
  __m512i th = carried_th;
  __m512i tl = _mm512_set1_epi16(static_cast<short>(time_low_));
  const __m512i tl_from_word = _mm512_permutexvar_epi16(_mm512_sub_epi16(il, one), low12);
  if (_mm512_mask_cmpneq_epi16_mask(kh, low12, carried_th) == 0) {
    // Every TIME_HIGH in the block repeats the value in force (cameras send them that way):
    // the time high part is constant and TIME_LOW is never reset.
    tl = _mm512_mask_mov_epi16(tl, _mm512_cmpgt_epu16_mask(il, zero), tl_from_word);
  } else {
    const __m512i ih = last_index(kh);
    th = _mm512_mask_permutexvar_epi16(carried_th, _mm512_test_epi16_mask(ih, ih),
                                       _mm512_sub_epi16(ih, one), low12);
    // A TIME_HIGH dropping by 2048 or more is a loop of the counter: the scalar loop counts it.
    const __m512i th_before = shift_one_lane(th, static_cast<std::uint16_t>(time_high_));
    if (_mm512_mask_cmpge_epu16_mask(kh, th_before,
                                     _mm512_add_epi16(low12, _mm512_set1_epi16(2048))) != 0) {
      return false;
    }
    // TIME_LOW in force: the last TIME_LOW if it follows the last changed TIME_HIGH, 0 if a
    // changed TIME_HIGH follows it, else the carried value.
    const __m512i ir = last_index(kh & _mm512_cmpneq_epi16_mask(low12, th_before));
    tl = _mm512_mask_mov_epi16(tl, _mm512_cmpgt_epu16_mask(ir, zero), zero);
    tl = _mm512_mask_mov_epi16(tl, _mm512_cmpgt_epu16_mask(il, ir), tl_from_word);
  }
  // Time relative to the loop base, 24 bits per lane; it must not go down.
  const __m512i t24_lo =
      _mm512_or_si512(_mm512_slli_epi32(_mm512_cvtepu16_epi32(_mm512_castsi512_si256(th)), 12),
                      _mm512_cvtepu16_epi32(_mm512_castsi512_si256(tl)));
  const __m512i t24_hi = _mm512_or_si512(
      _mm512_slli_epi32(_mm512_cvtepu16_epi32(_mm512_extracti64x4_epi64(th, 1)), 12),
      _mm512_cvtepu16_epi32(_mm512_extracti64x4_epi64(tl, 1)));
  const std::int64_t base = time_base_us_ + loops_;
  const auto last24 = static_cast<std::uint32_t>(t_us_ - base);
  const __m512i before_lo =
      _mm512_alignr_epi32(t24_lo, _mm512_set1_epi32(static_cast<int>(last24)), 15);
  const __m512i before_hi = _mm512_alignr_epi32(t24_hi, t24_lo, 15);
  if ((_mm512_cmplt_epu32_mask(t24_lo, before_lo) | _mm512_cmplt_epu32_mask(t24_hi, before_hi)) !=
      0) {
    return false;  // a step back: the scalar loop clamps and counts, or rejects it
  }
  const std::uint32_t kvect = kb | k12 | k8;
  if (_mm512_mask_cmpge_epu16_mask(kx | k12 | k8, y,
                                   _mm512_set1_epi16(static_cast<short>(height_))) != 0 ||
      _mm512_mask_cmpge_epu16_mask(kx, low11, _mm512_set1_epi16(static_cast<short>(width_))) != 0) {
    return false;  // pixels off the sensor: the scalar loop counts them
  }
  alignas(64) std::uint32_t t24[32];
  alignas(64) std::uint16_t ys[32];
  _mm512_store_si512(t24, t24_lo);
  _mm512_store_si512(t24 + 16, t24_hi);
  _mm512_store_si512(ys, y);

  // Emit, in word order, groups of 8 lanes.
  const __m512i p16 = _mm512_and_si512(_mm512_srli_epi16(v, 11), one);
  const __m512i pair_lo =
      _mm512_set_epi16(47, 15, 46, 14, 45, 13, 44, 12, 43, 11, 42, 10, 41, 9, 40, 8, 39, 7, 38, 6,
                       37, 5, 36, 4, 35, 3, 34, 2, 33, 1, 32, 0);
  const __m512i pair_hi =
      _mm512_set_epi16(63, 31, 62, 30, 61, 29, 60, 28, 59, 27, 58, 26, 57, 25, 56, 24, 55, 23, 54,
                       22, 53, 21, 52, 20, 51, 19, 50, 18, 49, 17, 48, 16);
  const __m512i xy[2] = {_mm512_permutex2var_epi16(low11, pair_lo, y),
                         _mm512_permutex2var_epi16(low11, pair_hi, y)};
  const __m512i p32[2] = {_mm512_cvtepu16_epi32(_mm512_castsi512_si256(p16)),
                          _mm512_cvtepu16_epi32(_mm512_extracti64x4_epi64(p16, 1))};
  const __m512i t32[2] = {t24_lo, t24_hi};
  const __m512i base64 = _mm512_set1_epi64(base);
  const __m512i events_0123 = _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0);
  const __m512i events_4567 = _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4);
  // Nothing is committed until the block is done: events written past ctx.output.out by a
  // block that is then declined are scratch, overwritten by the scalar loop.
  Event* out = ctx.output.out;
  std::uint32_t bx = base_x_;
  std::uint32_t bp = base_polarity_;
  for (std::uint32_t g = 0; g < 4; ++g) {
    const std::uint32_t half = g >> 1;
    if (((kvect >> (8 * g)) & 0xFFu) == 0) {
      const bool upper = (g & 1u) != 0;
      const __m256i t8 =
          upper ? _mm512_extracti64x4_epi64(t32[half], 1) : _mm512_castsi512_si256(t32[half]);
      const __m256i xy8 =
          upper ? _mm512_extracti64x4_epi64(xy[half], 1) : _mm512_castsi512_si256(xy[half]);
      const __m256i p8 =
          upper ? _mm512_extracti64x4_epi64(p32[half], 1) : _mm512_castsi512_si256(p32[half]);
      const __m512i t64 = _mm512_add_epi64(_mm512_cvtepu32_epi64(t8), base64);
      const __m512i tail = _mm512_or_si512(_mm512_cvtepu32_epi64(xy8),
                                           _mm512_slli_epi64(_mm512_cvtepu32_epi64(p8), 32));
      const std::uint32_t bits = (kx >> (8 * g)) & 0xFFu;
      const std::uint32_t first = bits & 0xFu, second = bits >> 4;
      // Each event is two 64-bit lanes: its mask bit, doubled.
      _mm512_storeu_si512(
          out, _mm512_maskz_compress_epi64(static_cast<__mmask8>(_pdep_u32(first, 0x55u) * 3u),
                                           _mm512_permutex2var_epi64(t64, events_0123, tail)));
      out += std::popcount(first);
      _mm512_storeu_si512(
          out, _mm512_maskz_compress_epi64(static_cast<__mmask8>(_pdep_u32(second, 0x55u) * 3u),
                                           _mm512_permutex2var_epi64(t64, events_4567, tail)));
      out += std::popcount(second);
      continue;
    }
    std::uint32_t lanes = ((kx | kvect) >> (8 * g)) & 0xFFu;
    while (lanes != 0) {
      const std::uint32_t i = 8 * g + static_cast<std::uint32_t>(std::countr_zero(lanes));
      lanes &= lanes - 1;
      const std::uint32_t w = load_le16(words + 2 * i);
      const std::int64_t t = base + t24[i];
      const std::uint32_t kind = w >> 12;
      if (kind == 0x2) {
        store_pair(out++, t,
                   std::uint64_t{w & 0x7FFu} | std::uint64_t{ys[i]} << 16 |
                       std::uint64_t{(w >> 11) & 1u} << 32);
      } else if (kind == 0x3) {
        bx = w & 0x7FFu;
        bp = (w >> 11) & 1u;
      } else {
        const std::uint32_t span = kind == 0x4 ? 12 : 8;
        std::uint32_t bits = w & ((1u << span) - 1u);
        if (bx + span > width_ && (bx >= width_ || (bits >> (width_ - bx)) != 0)) {
          return false;  // pixels past the last column: the scalar loop counts them
        }
        const std::uint64_t tail = std::uint64_t{ys[i]} << 16 | std::uint64_t{bp} << 32;
        while (bits != 0) {
          store_pair(out++, t, tail | (bx + static_cast<std::uint32_t>(std::countr_zero(bits))));
          bits &= bits - 1;
        }
        bx += span;
      }
    }
  }
  // Triggers, in word order.
  for (std::uint32_t lanes = kt; lanes != 0; lanes &= lanes - 1) {
    const auto i = static_cast<std::uint32_t>(std::countr_zero(lanes));
    const std::uint32_t w = load_le16(words + 2 * i);
    ctx.output.triggers->push_back(Trigger{base + t24[i],
                                           static_cast<std::uint8_t>((w >> 8) & 0xFu),
                                           static_cast<std::uint8_t>(w & 1u)});
  }
  // Commit the state in force after the last lane.
  ctx.counters.time_high_words += static_cast<unsigned>(std::popcount(kh));
  y_ = ys[31];
  y_valid_ = y_ < height_;
  time_low_ = t24[31] & 0xFFFu;
  time_high_ = t24[31] >> 12;
  high_part_us_ = base + (std::int64_t{time_high_} << 12);
  t_us_ = base + t24[31];
  base_x_ = bx;
  base_polarity_ = static_cast<std::uint8_t>(bp);
  ctx.guard.set_last_t_us(std::max(ctx.guard.last_t_us(), t_us_));
  ctx.output.out = out;
  return true;
}

#else  // not x86-64: the scalar loop only

bool evt3_simd_available() {
  return false;
}
bool Evt3Decoder::decode_block_simd(const std::uint8_t*, DecodeContext&) {
  return false;
}

#endif

}  // namespace evmocap::io::detail
