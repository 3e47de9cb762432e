// The AVX-512 EVT 3.0 block decoder: 32 words per step.
//
// The 32 words of a block sit in two registers of 16 u32 lanes (AVX-512 runs on two ports only,
// so every uop counts: u32 lanes need no narrowing or widening between steps). For every lane the
// row, TIME_HIGH and TIME_LOW in force are found from the last index of each word type at or
// before the lane (a per-lane leading-zero count of the type's bit mask) and gathered with
// vpermt2d; TIME_LOW resets where a TIME_HIGH changes value, as OpenEB decodes. Events are then
// emitted in word order, per half: the ADDR_X lanes between vector words by compressing times and
// (word, row) fields and interleaving them into events four at a time, each vector word by
// compressing a run of columns under its bit mask.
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

bool evt3_avx512_available() {
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512cd") &&
           __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("bmi2");
  }();
  return available;
}

namespace {

/// The 32 lanes of a block as two registers of 16 u32 lanes: lanes 0-15, then 16-31.
struct Halves {
  __m512i lo, hi;
};

/// The loop's constant vectors, built once per call and hidden from the optimiser: GCC would
/// otherwise rebuild most of them in every block from a general register, a port-5 broadcast
/// each (AVX-512 has two ports), where a register or a reload from the stack costs none.
struct Constants {
  __m512i type_y, type_x, type_low, type_high, type_trigger;  // u16 lanes
  __m512i vector_types, reserved_types, one16;                // type bits; u16 lanes
  __m512i low12, low11;                                       // u16 and u32 lanes alike
  __m512i below_lo, below_hi, n31, last_lane;                 // u32 lanes
  __m512i event_index[4], event_keep, event_shift;
  __m512i column_index[3], column_iota;
};

EVMOCAP_SIMD_TARGET inline __m512i hidden(__m512i v) {
  asm("" : "+v"(v));
  return v;
}

EVMOCAP_SIMD_TARGET inline Constants make_constants() {
  Constants c;
  c.type_y = hidden(_mm512_set1_epi16(0x0));
  c.type_x = hidden(_mm512_set1_epi16(0x2));
  c.type_low = hidden(_mm512_set1_epi16(0x6));
  c.type_high = hidden(_mm512_set1_epi16(0x8));
  c.type_trigger = hidden(_mm512_set1_epi16(0xA));
  c.vector_types = hidden(_mm512_set1_epi16(1 << 0x3 | 1 << 0x4 | 1 << 0x5));
  // Reserved types 0x1, 0xB and 0xC; the rest not named here (CONTINUED_4, padding, IMU,
  // OTHERS, CONTINUED_12) carry no state and emit nothing.
  c.reserved_types = hidden(_mm512_set1_epi16(1 << 0x1 | 1 << 0xB | 1 << 0xC));
  c.one16 = hidden(_mm512_set1_epi16(1));
  c.low12 = hidden(_mm512_set1_epi16(0xFFF));
  c.low11 = hidden(_mm512_set1_epi16(0x7FF));
  c.below_lo = hidden(_mm512_set_epi32(0xFFFF, 0x7FFF, 0x3FFF, 0x1FFF, 0xFFF, 0x7FF, 0x3FF, 0x1FF,
                                       0xFF, 0x7F, 0x3F, 0x1F, 0xF, 0x7, 0x3, 0x1));
  c.below_hi = hidden(_mm512_set_epi32(-1, 0x7FFFFFFF, 0x3FFFFFFF, 0x1FFFFFFF, 0xFFFFFFF, 0x7FFFFFF,
                                       0x3FFFFFF, 0x1FFFFFF, 0xFFFFFF, 0x7FFFFF, 0x3FFFFF, 0x1FFFFF,
                                       0xFFFFF, 0x7FFFF, 0x3FFFF, 0x1FFFF));
  c.n31 = hidden(_mm512_set1_epi32(31));
  c.last_lane = hidden(_mm512_set1_epi32(15));
  for (int i = 0; i < 4; ++i) {
    const int e = 4 * i;
    c.event_index[i] =
        hidden(_mm512_set_epi32(16 + e + 3, 16 + e + 3, 0, e + 3, 16 + e + 2, 16 + e + 2, 0, e + 2,
                                16 + e + 1, 16 + e + 1, 0, e + 1, 16 + e, 16 + e, 0, e));
  }
  c.event_keep = hidden(_mm512_set_epi32(
      0x800, static_cast<int>(0xFFFF07FFu), -1, -1, 0x800, static_cast<int>(0xFFFF07FFu), -1, -1,
      0x800, static_cast<int>(0xFFFF07FFu), -1, -1, 0x800, static_cast<int>(0xFFFF07FFu), -1, -1));
  c.event_shift = hidden(_mm512_set_epi32(11, 0, 0, 0, 11, 0, 0, 0, 11, 0, 0, 0, 11, 0, 0, 0));
  for (int i = 0; i < 3; ++i) {
    const int e = 4 * i;
    c.column_index[i] =
        hidden(_mm512_set_epi32(0, e + 3, 0, 0, 0, e + 2, 0, 0, 0, e + 1, 0, 0, 0, e, 0, 0));
  }
  c.column_iota = hidden(_mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0));
  return c;
}

EVMOCAP_SIMD_TARGET inline Halves widen(__m512i words16) {
  return {_mm512_cvtepu16_epi32(_mm512_castsi512_si256(words16)),
          _mm512_cvtepu16_epi32(_mm512_extracti64x4_epi64(words16, 1))};
}

/// For each lane i, the index of the last set bit of `mask` at or before i, or -1.
EVMOCAP_SIMD_TARGET inline Halves last_index(std::uint32_t mask, const Constants& c) {
  const __m512i m = _mm512_set1_epi32(static_cast<int>(mask));
  return {_mm512_sub_epi32(c.n31, _mm512_lzcnt_epi32(_mm512_and_si512(m, c.below_lo))),
          _mm512_sub_epi32(c.n31, _mm512_lzcnt_epi32(_mm512_and_si512(m, c.below_hi)))};
}

/// The value of `source` at the last lane of `mask` at or before each lane; `carried` before
/// the first.
EVMOCAP_SIMD_TARGET inline Halves in_force(std::uint32_t mask, const Halves& source,
                                           std::uint32_t carried, const Constants& c) {
  const Halves index = last_index(mask, c);
  const std::uint32_t before_first = (mask & (0u - mask)) - 1u;  // lanes below the lowest bit
  const __m512i value = _mm512_set1_epi32(static_cast<int>(carried));
  return {_mm512_mask_mov_epi32(_mm512_permutex2var_epi32(source.lo, index.lo, source.hi),
                                static_cast<__mmask16>(before_first), value),
          _mm512_mask_mov_epi32(_mm512_permutex2var_epi32(source.lo, index.hi, source.hi),
                                static_cast<__mmask16>(before_first >> 16), value)};
}

/// Lane i gets lane i - 1 of the block; lane 0 gets `first`.
EVMOCAP_SIMD_TARGET inline Halves shift_one_lane(const Halves& x, __m512i first) {
  return {_mm512_alignr_epi32(x.lo, first, 15), _mm512_alignr_epi32(x.hi, x.lo, 15)};
}

/// TIME_LOW in force given the last TIME_LOW word's value and index, and the index of the last
/// TIME_HIGH that changed value (-1: none): the word if it is the later, 0 if the TIME_HIGH is,
/// else the carried value.
EVMOCAP_SIMD_TARGET inline __m512i time_low_after_reset(__m512i word, __m512i i_reset,
                                                        __m512i i_low, std::uint32_t carried) {
  const __m512i r = _mm512_mask_mov_epi32(_mm512_set1_epi32(static_cast<int>(carried)),
                                          _mm512_cmpgt_epi32_mask(i_reset, _mm512_set1_epi32(-1)),
                                          _mm512_setzero_si512());
  return _mm512_mask_mov_epi32(r, _mm512_cmpgt_epi32_mask(i_low, i_reset), word);
}

/// Events e to e + 3 of compressed times and (word | row << 16) fields: per event the time's low
/// and high u32, then the field twice, masked into x | y << 16 and the polarity.
EVMOCAP_SIMD_TARGET inline __m512i four_events(__m512i times, __m512i fields, __m512i t_high, int e,
                                               const Constants& c) {
  const __m512i mixed = _mm512_mask_mov_epi32(
      _mm512_permutex2var_epi32(times, c.event_index[e / 4], fields), 0x2222, t_high);
  return _mm512_srlv_epi32(_mm512_and_si512(mixed, c.event_keep), c.event_shift);
}

/// Stores events e to e + 3 of a vector word: `event` (time and polarity) with the x | y << 16
/// fields e to e + 3 put in.
EVMOCAP_SIMD_TARGET inline void store_four_columns(unsigned char* bytes, __m512i event,
                                                   __m512i fields, int e, const Constants& c) {
  _mm512_storeu_si512(bytes + 16 * e,
                      _mm512_mask_permutexvar_epi32(event, 0x4444, c.column_index[e / 4], fields));
}

/// Writes the events of a vector word at `out`: one time, row and polarity, a run of columns
/// from `first_x_row` (x | y << 16) where `bits` is set. Writes 12 events' room at most (8 when
/// there are 8 or fewer). @return the new end.
EVMOCAP_SIMD_TARGET inline Event* store_vector_word(Event* out, std::int64_t t,
                                                    std::uint32_t first_x_row,
                                                    std::uint32_t polarity, std::uint32_t bits,
                                                    const Constants& c) {
  const __m512i columns =
      _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(first_x_row)), c.column_iota);
  const __m512i fields = _mm512_maskz_compress_epi32(static_cast<__mmask16>(bits), columns);
  const __m512i event =
      _mm512_mask_set1_epi32(_mm512_set1_epi64(t), 0x8888, static_cast<int>(polarity));
  auto* bytes = reinterpret_cast<unsigned char*>(out);
  store_four_columns(bytes, event, fields, 0, c);
  store_four_columns(bytes, event, fields, 4, c);
  const int count = std::popcount(bits);
  if (count > 8) store_four_columns(bytes, event, fields, 8, c);
  return out + count;
}

/// Writes the events of the lanes in `lanes` (ADDR_X words of one half) at `out`, in lane order.
/// Writes 16 events' room at most (8 when there are 8 or fewer). @return the new end.
EVMOCAP_SIMD_TARGET inline Event* emit_addr_x(Event* out, std::uint32_t lanes, __m512i t_low,
                                              __m512i t_high, __m512i word_row,
                                              const Constants& c) {
  const auto k = static_cast<__mmask16>(lanes);
  const __m512i times = _mm512_maskz_compress_epi32(k, t_low);
  const __m512i fields = _mm512_maskz_compress_epi32(k, word_row);
  auto* bytes = reinterpret_cast<unsigned char*>(out);
  _mm512_storeu_si512(bytes, four_events(times, fields, t_high, 0, c));
  _mm512_storeu_si512(bytes + 64, four_events(times, fields, t_high, 4, c));
  const int count = std::popcount(lanes);
  if (count > 8) {
    _mm512_storeu_si512(bytes + 128, four_events(times, fields, t_high, 8, c));
    _mm512_storeu_si512(bytes + 192, four_events(times, fields, t_high, 12, c));
  }
  return out + count;
}

/// What a block reads from and leaves to the next: the state in force after its last word.
struct BlockState {
  std::uint32_t y, time_low, time_high, x, polarity;
  std::uint32_t t24;  ///< time of the last word, relative to the loop base (24 bits)
  Event* out;
  unsigned time_high_words;
};

/// What stays fixed over a run of blocks.
struct BlockLimits {
  std::uint32_t width, height;
  std::int64_t base;          ///< time base plus counter loops, µs
  __m512i base_low;           ///< its low u32 in every lane
  __m512i t_high;             ///< its high u32 in every lane
  __m512i width16, height16;  ///< in every u16 lane
};

/// Decodes one block of 32 words into `s`. @return false, with `s` unchanged, when the block
/// holds anything left to the scalar loop.
[[gnu::always_inline]] EVMOCAP_SIMD_TARGET inline bool decode_block(
    const std::uint8_t* words, BlockState& s, const BlockLimits& limits, const Constants& c,
    std::vector<Trigger>& triggers) {
  const __m512i v = _mm512_loadu_si512(words);
  const __m512i type = _mm512_srli_epi16(v, 12);
  const __mmask32 ky = _mm512_cmpeq_epi16_mask(type, c.type_y);
  const __mmask32 kx = _mm512_cmpeq_epi16_mask(type, c.type_x);
  const __mmask32 kl = _mm512_cmpeq_epi16_mask(type, c.type_low);
  const __mmask32 kh = _mm512_cmpeq_epi16_mask(type, c.type_high);
  const __mmask32 kt = _mm512_cmpeq_epi16_mask(type, c.type_trigger);
  const __m512i type_bit = _mm512_sllv_epi16(c.one16, type);
  const __mmask32 kvect = _mm512_test_epi16_mask(type_bit, c.vector_types);
  if (_mm512_test_epi16_mask(type_bit, c.reserved_types) != 0) return false;

  const __m512i low12_16 = _mm512_and_si512(v, c.low12);
  const Halves w = widen(v);
  const Halves low12 = {_mm512_and_si512(w.lo, c.low12), _mm512_and_si512(w.hi, c.low12)};
  const Halves y =
      in_force(ky, {_mm512_and_si512(w.lo, c.low11), _mm512_and_si512(w.hi, c.low11)}, s.y, c);
  const __m512i carried_th = _mm512_set1_epi32(static_cast<int>(s.time_high));
  Halves th = {carried_th, carried_th};
  Halves tl;
  const bool time_high_repeats =
      _mm512_mask_cmpneq_epi16_mask(kh, low12_16,
                                    _mm512_set1_epi16(static_cast<short>(s.time_high))) == 0;
  if (time_high_repeats) {
    // Every TIME_HIGH in the block repeats the value in force (cameras send them that way):
    // the time high part is constant and TIME_LOW is never reset.
    tl = in_force(kl, low12, s.time_low, c);
  } else {
    th = in_force(kh, low12, s.time_high, c);
    // A TIME_HIGH dropping by 2048 or more is a loop of the counter: the scalar loop counts it.
    const Halves th_before = shift_one_lane(th, carried_th);
    const __m512i loop = _mm512_set1_epi32(2048);
    const auto kh_lo = static_cast<__mmask16>(kh), kh_hi = static_cast<__mmask16>(kh >> 16);
    if ((_mm512_mask_cmpge_epu32_mask(kh_lo, th_before.lo, _mm512_add_epi32(low12.lo, loop)) |
         _mm512_mask_cmpge_epu32_mask(kh_hi, th_before.hi, _mm512_add_epi32(low12.hi, loop))) !=
        0) {
      return false;
    }
    // TIME_LOW in force: the last TIME_LOW if it follows the last changed TIME_HIGH, 0 if a
    // changed TIME_HIGH follows it, else the carried value.
    const std::uint32_t changed =
        std::uint32_t{_mm512_mask_cmpneq_epu32_mask(kh_lo, low12.lo, th_before.lo)} |
        std::uint32_t{_mm512_mask_cmpneq_epu32_mask(kh_hi, low12.hi, th_before.hi)} << 16;
    const Halves ir = last_index(changed, c), il = last_index(kl, c);
    const Halves from_word = in_force(kl, low12, s.time_low, c);
    tl = {time_low_after_reset(from_word.lo, ir.lo, il.lo, s.time_low),
          time_low_after_reset(from_word.hi, ir.hi, il.hi, s.time_low)};
  }
  // Time relative to the loop base, 24 bits per lane; it must not go down.
  const Halves t24 = {_mm512_or_si512(_mm512_slli_epi32(th.lo, 12), tl.lo),
                      _mm512_or_si512(_mm512_slli_epi32(th.hi, 12), tl.hi)};
  const Halves before = shift_one_lane(t24, _mm512_set1_epi32(static_cast<int>(s.t24)));
  if ((_mm512_cmplt_epu32_mask(t24.lo, before.lo) | _mm512_cmplt_epu32_mask(t24.hi, before.hi)) !=
      0) {
    return false;  // a step back: the scalar loop clamps and counts, or rejects it
  }
  // Pixels off the sensor: the scalar loop counts them. An ADDR_X past the last column, any
  // ADDR_Y past the last row (whether or not a pixel follows it: the scalar loop sorts that
  // out), or a carried row past the last one with pixels before the block's first ADDR_Y.
  const std::uint32_t kpixels = kx | kvect;
  if (_mm512_mask_cmpge_epu16_mask(kx | ky, _mm512_and_si512(v, c.low11),
                                   _mm512_mask_blend_epi16(kx, limits.height16, limits.width16)) !=
          0 ||
      (s.y >= limits.height && (kpixels & ((ky & (0u - ky)) - 1u)) != 0)) {
    return false;
  }
  const Halves t_low = {_mm512_add_epi32(t24.lo, limits.base_low),
                        _mm512_add_epi32(t24.hi, limits.base_low)};
  const Halves word_row = {_mm512_or_si512(low12.lo, _mm512_slli_epi32(y.lo, 16)),
                           _mm512_or_si512(low12.hi, _mm512_slli_epi32(y.hi, 16))};

  // Emit in word order, by halves of 16 lanes.
  // Nothing is committed until the block is done: events written past s.out by a block that
  // is then declined are scratch, overwritten by the scalar loop.
  Event* out = s.out;
  std::uint32_t bx = s.x;
  std::uint32_t bp = s.polarity;
  const std::uint32_t kvect_all = kvect;
  if (kvect_all == 0) {
    // No vector words (sparse streams): each half's ADDR_X lanes at once.
    out = emit_addr_x(out, kx & 0xFFFFu, t_low.lo, limits.t_high, word_row.lo, c);
    out = emit_addr_x(out, kx >> 16, t_low.hi, limits.t_high, word_row.hi, c);
  } else {
    alignas(64) std::uint32_t t24s[32];
    alignas(64) std::uint32_t ys[32];
    _mm512_store_si512(t24s, t24.lo);
    _mm512_store_si512(t24s + 16, t24.hi);
    _mm512_store_si512(ys, y.lo);
    _mm512_store_si512(ys + 16, y.hi);
    for (std::uint32_t h = 0; h < 2; ++h) {
      const __m512i half_t_low = h == 0 ? t_low.lo : t_low.hi;
      const __m512i half_word_row = h == 0 ? word_row.lo : word_row.hi;
      const std::uint32_t half_x = (kx >> (16 * h)) & 0xFFFFu;
      const std::uint32_t half_vect = (kvect_all >> (16 * h)) & 0xFFFFu;
      // ADDR_X runs between vector words at once, the vector words one by one.
      std::uint32_t next_lane = 0;  // lanes below it are done
      for (std::uint32_t vector_lanes = half_vect; vector_lanes != 0;
           vector_lanes &= vector_lanes - 1) {
        const auto lane = static_cast<std::uint32_t>(std::countr_zero(vector_lanes));
        const std::uint32_t run = half_x & ((1u << lane) - 1u) & ~((1u << next_lane) - 1u);
        if (run != 0) out = emit_addr_x(out, run, half_t_low, limits.t_high, half_word_row, c);
        next_lane = lane + 1;
        const std::uint32_t i = 16 * h + lane;
        const std::uint32_t word = load_le16(words + 2 * i);
        if (word >> 12 == 0x3) {
          bx = word & 0x7FFu;
          bp = (word >> 11) & 1u;
          continue;
        }
        const std::uint32_t span = word >> 12 == 0x4 ? 12 : 8;
        const std::uint32_t bits = word & ((1u << span) - 1u);
        if (bx + span > limits.width &&
            (bx >= limits.width || (bits >> (limits.width - bx)) != 0)) {
          return false;  // pixels past the last column: the scalar loop counts them
        }
        out = store_vector_word(out, limits.base + t24s[i], bx | ys[i] << 16, bp, bits, c);
        bx += span;
      }
      const std::uint32_t rest = half_x & ~((1u << next_lane) - 1u);
      if (rest != 0) out = emit_addr_x(out, rest, half_t_low, limits.t_high, half_word_row, c);
    }
  }
  // Triggers, in word order.
  if (kt != 0) [[unlikely]] {
    alignas(64) std::uint32_t t24s[32];
    _mm512_store_si512(t24s, t24.lo);
    _mm512_store_si512(t24s + 16, t24.hi);
    for (std::uint32_t lanes = kt; lanes != 0; lanes &= lanes - 1) {
      const auto i = static_cast<std::uint32_t>(std::countr_zero(lanes));
      const std::uint32_t word = load_le16(words + 2 * i);
      triggers.push_back(Trigger{limits.base + t24s[i],
                                 static_cast<std::uint8_t>((word >> 8) & 0xFu),
                                 static_cast<std::uint8_t>(word & 1u)});
    }
  }
  // The state in force after the last lane, for the next block: read from the last word of
  // its type (scalar ports, a shorter chain from block to block), or from lane 31 when a
  // TIME_HIGH changed.
  if (ky != 0) s.y = load_le16(words + 2 * (31 - std::countl_zero(ky))) & 0x7FFu;
  if (time_high_repeats) {
    if (kl != 0) s.time_low = load_le16(words + 2 * (31 - std::countl_zero(kl))) & 0xFFFu;
  } else {
    const auto t24_last = static_cast<std::uint32_t>(
        _mm_cvtsi128_si32(_mm512_castsi512_si128(_mm512_permutexvar_epi32(c.last_lane, t24.hi))));
    s.time_low = t24_last & 0xFFFu;
    s.time_high = t24_last >> 12;
  }
  s.t24 = s.time_high << 12 | s.time_low;
  s.x = bx;
  s.polarity = bp;
  s.out = out;
  s.time_high_words += static_cast<unsigned>(std::popcount(kh));
  return true;
}

}  // namespace

EVMOCAP_SIMD_TARGET std::size_t Evt3Decoder::decode_blocks_avx512(const std::uint8_t* words,
                                                                  std::size_t blocks,
                                                                  DecodeContext& ctx) {
  if (!have_time_ || t_us_ != high_part_us_ + time_low_) return 0;  // no time yet, or clamped
  const std::int64_t base = time_base_us_ + loops_;
  // Times as u32 low and high halves; a block whose times carry into the high half is left to
  // the scalar loop (once every 71 minutes of sensor time).
  const auto base_low = static_cast<std::uint32_t>(base);
  if (base_low > 0xFFFFFFFFu - 0xFFFFFFu) return 0;
  const BlockLimits limits{
      width_,
      height_,
      base,
      _mm512_set1_epi32(static_cast<int>(base_low)),
      _mm512_set1_epi32(static_cast<int>(static_cast<std::uint64_t>(base) >> 32)),
      _mm512_set1_epi16(static_cast<short>(width_)),
      _mm512_set1_epi16(static_cast<short>(height_))};
  BlockState s{y_,
               time_low_,
               time_high_,
               base_x_,
               base_polarity_,
               static_cast<std::uint32_t>(t_us_ - base),
               ctx.output.out,
               0};
  Event* const out_end = ctx.output.out_end;
  std::vector<Trigger>& triggers = *ctx.output.triggers;
  const Constants constants = make_constants();
  std::size_t done = 0;
  while (done < blocks && out_end - s.out >= static_cast<std::ptrdiff_t>(kBlockRoom) &&
         decode_block(words + done * kBlockWords * kWordBytes, s, limits, constants, triggers)) {
    ++done;
  }
  if (done != 0) {
    commit_blocks({s.y, s.time_low, s.time_high, s.x, s.polarity, s.time_high_words, s.out}, ctx);
  }
  return done;
}

#else  // not x86-64: the scalar loop only

bool evt3_avx512_available() {
  return false;
}
std::size_t Evt3Decoder::decode_blocks_simd(const std::uint8_t*, std::size_t, DecodeContext&) {
  return 0;
}

#endif

}  // namespace evmocap::io::detail
