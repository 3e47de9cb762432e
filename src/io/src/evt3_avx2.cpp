// The AVX2 EVT 3.0 block decoder, for CPUs without AVX-512: 32 words per step.
//
// The words sit in two registers of 16 u16 lanes. The row and the TIME_LOW in force at every
// lane come from a prefix maximum over the lanes (three shift-and-max steps within each 128-bit
// half, then the low half's last lane into the high half): a row is keyed by its lane above its
// value, so the latest row wins, and TIME_LOW needs no key, as it must not go down within a
// block. Each half's ADDR_X lanes are then compressed by a pshufb, the high half's moved in
// after the low half's, and interleaved into events, two 16-byte events a store. Vector words
// between them are taken one by one, their columns compressed through a vpermd table.
//
// A block that holds anything else (a TIME_HIGH that changes value, reserved words, time
// stepping back, a pixel off the sensor, no time yet) is declined before anything is changed,
// and the scalar loop in evt_decoders.hpp decodes it: that loop defines the behaviour, and the
// tests check that both paths agree word for word.

#include <array>
#include <bit>
#include <cstring>

#include "detail/evt_decoders.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#define EVMOCAP_AVX2_TARGET __attribute__((target("avx2,bmi,popcnt")))
#endif

namespace evmocap::io::detail {

#if defined(__x86_64__)

Evt3Simd evt3_simd_level() {
  static const Evt3Simd level = [] {
    if (evt3_avx512_available()) return Evt3Simd::kAvx512;
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi") &&
        __builtin_cpu_supports("popcnt")) {
      return Evt3Simd::kAvx2;
    }
    return Evt3Simd::kNone;
  }();
  return level;
}

namespace {

/// For every 8-bit lane mask, the indices of its set lanes in order, a nibble each: the
/// vpermd indices that compress those lanes to the front.
constexpr std::array<std::uint32_t, 256> make_compress_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t mask = 0; mask < 256; ++mask) {
    std::uint32_t packed = 0;
    std::uint32_t count = 0;
    for (std::uint32_t lane = 0; lane < 8; ++lane) {
      if ((mask >> lane & 1u) != 0) packed |= lane << (4 * count++);
    }
    table[mask] = packed;
  }
  return table;
}
constexpr std::array<std::uint32_t, 256> kCompressTable = make_compress_table();

using ByteShuffle = std::array<std::uint8_t, 16>;
constexpr std::uint8_t kZeroByte = 0x80;  // a pshufb index that gives 0

/// For every 8-bit mask of u16 lanes, the pshufb indices that move those lanes to the front,
/// in order, and zero the rest.
constexpr std::array<ByteShuffle, 256> make_u16_compress_table() {
  std::array<ByteShuffle, 256> table{};
  for (std::uint32_t mask = 0; mask < 256; ++mask) {
    ByteShuffle& shuffle = table[mask];
    shuffle.fill(kZeroByte);
    std::uint32_t count = 0;
    for (std::uint32_t lane = 0; lane < 8; ++lane) {
      if ((mask >> lane & 1u) == 0) continue;
      shuffle[2 * count] = static_cast<std::uint8_t>(2 * lane);
      shuffle[2 * count + 1] = static_cast<std::uint8_t>(2 * lane + 1);
      ++count;
    }
  }
  return table;
}
alignas(64) constexpr std::array<ByteShuffle, 256> kU16CompressTable = make_u16_compress_table();

/// For n = 0 to 8, the pshufb indices that move u16 lanes up by n (`up`: lane i to i + n) or
/// down by 8 - n (`down`: lane i to i - (8 - n)), zeroing the lanes left empty.
constexpr std::array<ByteShuffle, 9> make_u16_shift_table(bool up) {
  std::array<ByteShuffle, 9> table{};
  for (int n = 0; n <= 8; ++n) {
    for (int byte = 0; byte < 16; ++byte) {
      const int from = up ? byte - 2 * n : byte + 2 * (8 - n);
      table[static_cast<std::size_t>(n)][static_cast<std::size_t>(byte)] =
          from >= 0 && from < 16 ? static_cast<std::uint8_t>(from) : kZeroByte;
    }
  }
  return table;
}
alignas(64) constexpr std::array<ByteShuffle, 9> kU16ShiftUp = make_u16_shift_table(true);
alignas(64) constexpr std::array<ByteShuffle, 9> kU16ShiftDown = make_u16_shift_table(false);

/// Lane i gets the maximum of lanes 0 to i (u16 lanes): within each 128-bit half in three
/// shift-and-max steps, then the low half's last lane into the high half.
EVMOCAP_AVX2_TARGET inline __m256i prefix_max_u16(__m256i x) {
  x = _mm256_max_epu16(x, _mm256_bslli_epi128(x, 2));
  x = _mm256_max_epu16(x, _mm256_bslli_epi128(x, 4));
  x = _mm256_max_epu16(x, _mm256_bslli_epi128(x, 8));
  const __m256i last_lane = _mm256_shuffle_epi8(x, _mm256_set1_epi16(0x0F0E));
  return _mm256_max_epu16(x, _mm256_permute2x128_si256(last_lane, last_lane, 0x08));
}

/// The lanes of 32 word types (bytes, in word order) equal to `type`, as a bit mask.
EVMOCAP_AVX2_TARGET inline std::uint32_t type_mask(__m256i types, char type) {
  return static_cast<std::uint32_t>(
      _mm256_movemask_epi8(_mm256_cmpeq_epi8(types, _mm256_set1_epi8(type))));
}

/// What a block reads from and leaves to the next.
struct BlockState {
  std::uint32_t y, time_low, x, polarity;
  Event* out;
  unsigned time_high_words;
};

/// What stays fixed over a run of blocks.
struct BlockLimits {
  std::uint32_t width, height;
  std::uint32_t time_high;    ///< in force, and repeated by every TIME_HIGH a block may hold
  std::int64_t time_high_us;  ///< time base, counter loops and TIME_HIGH, µs
  std::uint32_t time_high_low32, time_high_high32;  ///< its low and high u32
  __m256i last_column16, last_row16;                ///< in every u16 lane
};

/// The 16 words of one register, decoded to the lane fields events are made of.
struct Lanes {
  __m256i words;     ///< as read
  __m256i y;         ///< the row in force
  __m256i time_low;  ///< the TIME_LOW in force
};

/// The vpermd indices that move the lanes of `mask` (8 bits) to the front, in lane order.
EVMOCAP_AVX2_TARGET inline __m256i compress_index(std::uint32_t mask) {
  return _mm256_and_si256(
      _mm256_srlv_epi32(_mm256_set1_epi32(static_cast<int>(kCompressTable[mask])),
                        _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28)),
      _mm256_set1_epi32(0xF));
}

/// Stores the first `count` (8 at most) lanes of three u32 vectors as events: each with the
/// time's low u32 from `time_low32`, x | y << 16 from `xy` and the polarity from `polarity`.
/// Writes 8 events' room at most (4 when there are 4 or fewer). @return the new end.
EVMOCAP_AVX2_TARGET inline Event* store_events(Event* out, int count, __m256i time_low32,
                                               __m256i xy, __m256i polarity,
                                               const BlockLimits& limits) {
  const __m256i time_high32 = _mm256_set1_epi32(static_cast<int>(limits.time_high_high32));
  // Per event the time's low and high u32, x | y << 16, the polarity: events 0 and 4 in one
  // register, 1 and 5 in the next, and so on.
  const __m256i times_low = _mm256_unpacklo_epi32(time_low32, time_high32);
  const __m256i times_high = _mm256_unpackhi_epi32(time_low32, time_high32);
  const __m256i tails_low = _mm256_unpacklo_epi32(xy, polarity);
  const __m256i tails_high = _mm256_unpackhi_epi32(xy, polarity);
  const __m256i e04 = _mm256_unpacklo_epi64(times_low, tails_low);
  const __m256i e15 = _mm256_unpackhi_epi64(times_low, tails_low);
  const __m256i e26 = _mm256_unpacklo_epi64(times_high, tails_high);
  const __m256i e37 = _mm256_unpackhi_epi64(times_high, tails_high);
  auto* bytes = reinterpret_cast<unsigned char*>(out);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(bytes), _mm256_permute2x128_si256(e04, e15, 0x20));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(bytes + 32),
                      _mm256_permute2x128_si256(e26, e37, 0x20));
  if (count > 4) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(bytes + 64),
                        _mm256_permute2x128_si256(e04, e15, 0x31));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(bytes + 96),
                        _mm256_permute2x128_si256(e26, e37, 0x31));
  }
  return out + count;
}

/// Writes `count` (8 at most) events at `out` from the first lanes of three u16 vectors: the
/// TIME_LOW in force, the word and the row in force. @return the new end.
EVMOCAP_AVX2_TARGET inline Event* emit_eight(Event* out, int count, __m128i time_low, __m128i word,
                                             __m128i y, const BlockLimits& limits) {
  const __m256i time_low32 = _mm256_add_epi32(
      _mm256_cvtepu16_epi32(time_low), _mm256_set1_epi32(static_cast<int>(limits.time_high_low32)));
  // word | row << 16: the column in bits 0-10, the polarity in bit 11.
  const __m256i fields = _mm256_inserti128_si256(
      _mm256_castsi128_si256(_mm_unpacklo_epi16(word, y)), _mm_unpackhi_epi16(word, y), 1);
  return store_events(out, count, time_low32,
                      _mm256_and_si256(fields, _mm256_set1_epi32(static_cast<int>(0xFFFF07FFu))),
                      _mm256_and_si256(_mm256_srli_epi32(fields, 11), _mm256_set1_epi32(1)),
                      limits);
}

EVMOCAP_AVX2_TARGET inline __m128i load_shuffle(const ByteShuffle& shuffle) {
  return _mm_load_si128(reinterpret_cast<const __m128i*>(shuffle.data()));
}

/// The first eight lanes of a register whose halves were each compressed, the high half's
/// moved up (`up`) past the low half's.
EVMOCAP_AVX2_TARGET inline __m128i first_eight(__m256i compressed, __m128i up) {
  return _mm_or_si128(_mm256_castsi256_si128(compressed),
                      _mm_shuffle_epi8(_mm256_extracti128_si256(compressed, 1), up));
}

/// Writes the events of the ADDR_X lanes in `mask` (16 bits) of a register's `lanes` at `out`,
/// in lane order. Each 128-bit half is compressed by a pshufb, and the high half's lanes are
/// moved in after the low half's: eight events' work when there are 8 or fewer.
/// @return the new end.
EVMOCAP_AVX2_TARGET inline Event* emit_sixteen(Event* out, std::uint32_t mask, const Lanes& lanes,
                                               const BlockLimits& limits) {
  const std::uint32_t low_mask = mask & 0xFFu, high_mask = mask >> 8;
  const auto low_count = static_cast<std::size_t>(std::popcount(low_mask));
  const int count = std::popcount(mask);
  const __m256i compress =
      _mm256_inserti128_si256(_mm256_castsi128_si256(load_shuffle(kU16CompressTable[low_mask])),
                              load_shuffle(kU16CompressTable[high_mask]), 1);
  const __m256i time_low = _mm256_shuffle_epi8(lanes.time_low, compress);
  const __m256i word = _mm256_shuffle_epi8(lanes.words, compress);
  const __m256i y = _mm256_shuffle_epi8(lanes.y, compress);
  const __m128i up = load_shuffle(kU16ShiftUp[low_count]);
  out = emit_eight(out, std::min(count, 8), first_eight(time_low, up), first_eight(word, up),
                   first_eight(y, up), limits);
  if (count > 8) {
    const __m128i down = load_shuffle(kU16ShiftDown[low_count]);
    out = emit_eight(out, count - 8, _mm_shuffle_epi8(_mm256_extracti128_si256(time_low, 1), down),
                     _mm_shuffle_epi8(_mm256_extracti128_si256(word, 1), down),
                     _mm_shuffle_epi8(_mm256_extracti128_si256(y, 1), down), limits);
  }
  return out;
}

/// Writes the events of the ADDR_X lanes in `mask` (32 bits) at `out`, in lane order.
/// @return the new end.
EVMOCAP_AVX2_TARGET inline Event* emit_addr_x(Event* out, std::uint32_t mask, const Lanes& lanes0,
                                              const Lanes& lanes1, const BlockLimits& limits) {
  if ((mask & 0xFFFFu) != 0) out = emit_sixteen(out, mask & 0xFFFFu, lanes0, limits);
  if ((mask >> 16) != 0) out = emit_sixteen(out, mask >> 16, lanes1, limits);
  return out;
}

/// Writes the events of a vector word at `out`: one time, row and polarity, the columns from
/// `first_x` where `bits` (12 at most) is set. @return the new end.
EVMOCAP_AVX2_TARGET inline Event* emit_vector_word(Event* out, std::uint32_t time_low32,
                                                   std::uint32_t first_x, std::uint32_t y,
                                                   std::uint32_t polarity, std::uint32_t bits,
                                                   const BlockLimits& limits) {
  const __m256i time = _mm256_set1_epi32(static_cast<int>(time_low32));
  const __m256i p = _mm256_set1_epi32(static_cast<int>(polarity));
  const __m256i xy = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(first_x | y << 16)),
                                      _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  if ((bits & 0xFFu) != 0) {
    out = store_events(out, std::popcount(bits & 0xFFu), time,
                       _mm256_permutevar8x32_epi32(xy, compress_index(bits & 0xFFu)), p, limits);
  }
  if ((bits >> 8) != 0) {
    const __m256i xy8 = _mm256_add_epi32(xy, _mm256_set1_epi32(8));
    out = store_events(out, std::popcount(bits >> 8), time,
                       _mm256_permutevar8x32_epi32(xy8, compress_index(bits >> 8)), p, limits);
  }
  return out;
}

/// The payload of the last word of `mask` among `words`, or `otherwise` when there is none.
inline std::uint32_t last_payload(const std::uint8_t* words, std::uint32_t mask, std::uint32_t bits,
                                  std::uint32_t otherwise) {
  if (mask == 0) return otherwise;
  return load_le16(words + 2 * (31 - std::countl_zero(mask))) & bits;
}

/// The row, TIME_LOW and column of every lane of a register of 16 words; `y_before` and
/// `time_low_before` are in force before its first lane. @return false when a TIME_LOW steps
/// back.
EVMOCAP_AVX2_TARGET inline bool decode_lanes(__m256i words, __m256i type, std::uint32_t y_before,
                                             std::uint32_t time_low_before, Lanes& lanes) {
  const __m256i low11 = _mm256_and_si256(words, _mm256_set1_epi16(0x7FF));
  const __m256i low12 = _mm256_and_si256(words, _mm256_set1_epi16(0xFFF));
  const __m256i is_y = _mm256_cmpeq_epi16(type, _mm256_setzero_si256());
  const __m256i is_low = _mm256_cmpeq_epi16(type, _mm256_set1_epi16(0x6));
  // A row's key: its lane + 1 in bits 11-15, above its value, so the latest row is the largest.
  const __m256i lane_key = _mm256_setr_epi16(
      1 << 11, 2 << 11, 3 << 11, 4 << 11, 5 << 11, 6 << 11, 7 << 11, 8 << 11, 9 << 11, 10 << 11,
      11 << 11, 12 << 11, 13 << 11, 14 << 11, 15 << 11, static_cast<short>(16 << 11));
  const __m256i y_key = _mm256_and_si256(is_y, _mm256_or_si256(lane_key, low11));
  lanes.y = _mm256_and_si256(
      _mm256_max_epu16(prefix_max_u16(y_key), _mm256_set1_epi16(static_cast<short>(y_before))),
      _mm256_set1_epi16(0x7FF));
  lanes.time_low = _mm256_max_epu16(prefix_max_u16(_mm256_and_si256(is_low, low12)),
                                    _mm256_set1_epi16(static_cast<short>(time_low_before)));
  lanes.words = words;
  // A TIME_LOW below the one in force is a step back: the scalar loop clamps and counts it.
  return _mm256_testz_si256(_mm256_andnot_si256(_mm256_cmpeq_epi16(lanes.time_low, low12), is_low),
                            is_low) != 0;
}

/// A lane whose pixel is off the sensor: an ADDR_X past the last column or an ADDR_Y past the
/// last row.
EVMOCAP_AVX2_TARGET inline __m256i off_sensor(__m256i words, __m256i type,
                                              const BlockLimits& limits) {
  const __m256i low11 = _mm256_and_si256(words, _mm256_set1_epi16(0x7FF));
  const __m256i off_x = _mm256_and_si256(_mm256_cmpeq_epi16(type, _mm256_set1_epi16(0x2)),
                                         _mm256_cmpgt_epi16(low11, limits.last_column16));
  const __m256i off_y = _mm256_and_si256(_mm256_cmpeq_epi16(type, _mm256_setzero_si256()),
                                         _mm256_cmpgt_epi16(low11, limits.last_row16));
  return _mm256_or_si256(off_x, off_y);
}

/// Decodes one block of 32 words into `s`. @return false, with `s` unchanged, when the block
/// holds anything left to the scalar loop.
[[gnu::always_inline]] EVMOCAP_AVX2_TARGET inline bool decode_block(
    const std::uint8_t* words, BlockState& s, const BlockLimits& limits,
    std::vector<Trigger>& triggers) {
  const __m256i v0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(words));
  const __m256i v1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(words + 32));
  const __m256i type0 = _mm256_srli_epi16(v0, 12), type1 = _mm256_srli_epi16(v1, 12);
  // Reserved types (0x1, 0xB and 0xC), by a byte look-up of the type. The rest not named here
  // (CONTINUED_4, padding, IMU, OTHERS, CONTINUED_12) carry no state and emit nothing.
  const __m256i declined_types =
      _mm256_setr_epi8(0, -1, 0, 0, 0, 0, 0, 0, 0, 0, 0, -1, -1, 0, 0, 0,  //
                       0, -1, 0, 0, 0, 0, 0, 0, 0, 0, 0, -1, -1, 0, 0, 0);
  const __m256i declined = _mm256_or_si256(_mm256_shuffle_epi8(declined_types, type0),
                                           _mm256_shuffle_epi8(declined_types, type1));
  if (_mm256_testz_si256(declined, declined) == 0) return false;
  if (_mm256_testz_si256(
          _mm256_or_si256(off_sensor(v0, type0, limits), off_sensor(v1, type1, limits)),
          _mm256_set1_epi8(-1)) == 0) {
    return false;  // pixels off the sensor: the scalar loop counts them
  }
  // The types as bytes in word order (packing interleaves the registers' 128-bit halves).
  const __m256i types = _mm256_permute4x64_epi64(_mm256_packus_epi16(type0, type1), 0xD8);
  const std::uint32_t kx = type_mask(types, 0x2);
  const std::uint32_t ky = type_mask(types, 0x0);
  const std::uint32_t kl = type_mask(types, 0x6);
  const std::uint32_t kh = type_mask(types, 0x8);
  const std::uint32_t kt = type_mask(types, 0xA);
  const std::uint32_t kvect = type_mask(types, 0x3) | type_mask(types, 0x4) | type_mask(types, 0x5);
  // A carried row past the last one, with pixels before the block's first ADDR_Y.
  if (s.y >= limits.height && ((kx | kvect) & ((ky & (0u - ky)) - 1u)) != 0) return false;
  // A TIME_HIGH that changes value resets TIME_LOW, or loops the counter: the scalar loop's.
  for (std::uint32_t lanes = kh; lanes != 0; lanes &= lanes - 1) {
    const auto i = static_cast<std::uint32_t>(std::countr_zero(lanes));
    if ((load_le16(words + 2 * i) & 0xFFFu) != limits.time_high) return false;
  }
  Lanes lanes0, lanes1;
  const std::uint32_t y_middle = last_payload(words, ky & 0xFFFFu, 0x7FFu, s.y);
  const std::uint32_t time_low_middle = last_payload(words, kl & 0xFFFFu, 0xFFFu, s.time_low);
  if (!decode_lanes(v0, type0, s.y, s.time_low, lanes0) ||
      !decode_lanes(v1, type1, y_middle, time_low_middle, lanes1)) {
    return false;
  }
  // Nothing is committed until the block is done: events written past s.out by a block that
  // is then declined are scratch, overwritten by the scalar loop.
  Event* out = s.out;
  std::uint32_t bx = s.x;
  std::uint32_t bp = s.polarity;
  if (kvect == 0) {
    out = emit_addr_x(out, kx, lanes0, lanes1, limits);
  } else {
    // ADDR_X runs between vector words at once, the vector words one by one.
    alignas(32) std::uint16_t time_lows[32];
    alignas(32) std::uint16_t ys[32];
    _mm256_store_si256(reinterpret_cast<__m256i*>(time_lows), lanes0.time_low);
    _mm256_store_si256(reinterpret_cast<__m256i*>(time_lows + 16), lanes1.time_low);
    _mm256_store_si256(reinterpret_cast<__m256i*>(ys), lanes0.y);
    _mm256_store_si256(reinterpret_cast<__m256i*>(ys + 16), lanes1.y);
    std::uint64_t done_lanes = 0;  // a mask of the lanes below the next
    for (std::uint32_t vector_lanes = kvect; vector_lanes != 0; vector_lanes &= vector_lanes - 1) {
      const auto lane = static_cast<std::uint32_t>(std::countr_zero(vector_lanes));
      const std::uint64_t below = (std::uint64_t{1} << lane) - 1u;
      const auto run = static_cast<std::uint32_t>(kx & below & ~done_lanes);
      if (run != 0) out = emit_addr_x(out, run, lanes0, lanes1, limits);
      done_lanes = below << 1 | 1u;
      const std::uint32_t word = load_le16(words + 2 * lane);
      if (word >> 12 == 0x3) {
        bx = word & 0x7FFu;
        bp = (word >> 11) & 1u;
        continue;
      }
      const std::uint32_t span = word >> 12 == 0x4 ? 12 : 8;
      const std::uint32_t bits = word & ((1u << span) - 1u);
      if (bx + span > limits.width && (bx >= limits.width || (bits >> (limits.width - bx)) != 0)) {
        return false;  // pixels past the last column: the scalar loop counts them
      }
      out = emit_vector_word(out, limits.time_high_low32 + time_lows[lane], bx, ys[lane], bp, bits,
                             limits);
      bx += span;
    }
    const auto rest = static_cast<std::uint32_t>(kx & ~done_lanes);
    if (rest != 0) out = emit_addr_x(out, rest, lanes0, lanes1, limits);
  }
  if (kt != 0) [[unlikely]] {
    alignas(32) std::uint16_t time_lows[32];
    _mm256_store_si256(reinterpret_cast<__m256i*>(time_lows), lanes0.time_low);
    _mm256_store_si256(reinterpret_cast<__m256i*>(time_lows + 16), lanes1.time_low);
    for (std::uint32_t lanes = kt; lanes != 0; lanes &= lanes - 1) {
      const auto i = static_cast<std::uint32_t>(std::countr_zero(lanes));
      const std::uint32_t word = load_le16(words + 2 * i);
      triggers.push_back(Trigger{limits.time_high_us + time_lows[i],
                                 static_cast<std::uint8_t>((word >> 8) & 0xFu),
                                 static_cast<std::uint8_t>(word & 1u)});
    }
  }
  s.y = last_payload(words, ky, 0x7FFu, s.y);
  s.time_low = last_payload(words, kl, 0xFFFu, s.time_low);
  s.x = bx;
  s.polarity = bp;
  s.out = out;
  s.time_high_words += static_cast<unsigned>(std::popcount(kh));
  return true;
}

}  // namespace

EVMOCAP_AVX2_TARGET std::size_t Evt3Decoder::decode_blocks_avx2(const std::uint8_t* words,
                                                                std::size_t blocks,
                                                                DecodeContext& ctx) {
  if (!have_time_ || t_us_ != high_part_us_ + time_low_) return 0;  // no time yet, or clamped
  // Times as u32 low and high halves; a block whose times carry into the high half is left to
  // the scalar loop (once every 71 minutes of sensor time).
  const auto high_low32 = static_cast<std::uint32_t>(high_part_us_);
  if (high_low32 > 0xFFFFFFFFu - 0xFFFu) return 0;
  if (width_ == 0 || height_ == 0) return 0;
  const std::uint32_t addressable = 2048;  // 11-bit addresses
  BlockLimits limits{};
  limits.width = width_;
  limits.height = height_;
  limits.time_high = time_high_;
  limits.time_high_us = high_part_us_;
  limits.time_high_low32 = high_low32;
  limits.time_high_high32 =
      static_cast<std::uint32_t>(static_cast<std::uint64_t>(high_part_us_) >> 32);
  limits.last_column16 = _mm256_set1_epi16(static_cast<short>(std::min(width_, addressable) - 1));
  limits.last_row16 = _mm256_set1_epi16(static_cast<short>(std::min(height_, addressable) - 1));
  BlockState s{y_, time_low_, base_x_, base_polarity_, ctx.output.out, 0};
  Event* const out_end = ctx.output.out_end;
  std::vector<Trigger>& triggers = *ctx.output.triggers;
  std::size_t done = 0;
  while (done < blocks && out_end - s.out >= static_cast<std::ptrdiff_t>(kBlockRoom) &&
         decode_block(words + done * kBlockWords * kWordBytes, s, limits, triggers)) {
    ++done;
  }
  if (done != 0) {
    commit_blocks({s.y, s.time_low, time_high_, s.x, s.polarity, s.time_high_words, s.out}, ctx);
  }
  return done;
}

#else  // not x86-64: the scalar loop only

Evt3Simd evt3_simd_level() {
  return Evt3Simd::kNone;
}
std::size_t Evt3Decoder::decode_blocks_avx2(const std::uint8_t*, std::size_t, DecodeContext&) {
  return 0;
}

#endif

}  // namespace evmocap::io::detail
