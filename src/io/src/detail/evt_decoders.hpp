#pragma once

// Internal: Prophesee EVT 2.0, 2.1 and 3.0 word decoders. Stateful (time high, row, vector base),
// so a stream can be fed in pieces: RAW files in windows, ROS messages one after another.
// Decoding uses explicit shifts and masks; every decoded pixel is checked against the limits.

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <evmocap/io/bytes.hpp>
#include <string>

#include "reader_base.hpp"

namespace evmocap::io::detail {

/// The EVT 3.0 block decoders a CPU can run.
enum class Evt3Simd : std::uint8_t { kNone, kAvx2, kAvx512 };

/// True when this CPU runs the AVX-512 EVT 3.0 block decoder (checked once).
bool evt3_avx512_available();
/// The best EVT 3.0 block decoder this CPU runs (checked once).
Evt3Simd evt3_simd_level();

/// Everything a decoder call needs besides its own state.
struct DecodeContext {
  DecodeOutput& output;
  ReadCounters& counters;
  TimeGuard& guard;
  const std::string& file;
  std::uint64_t base_offset;  ///< file offset of the first byte passed in
  void note_problem(std::uint64_t offset) const {
    if (!counters.first_problem_offset) counters.first_problem_offset = offset;
  }
};

/// EVT 3.0: 16-bit words.
class Evt3Decoder {
 public:
  /// @param limits pixels at or beyond these are dropped and counted.
  /// @param time_base_us added to every decoded time (0 for raw sensor time).
  /// @param simd use a block decoder (AVX-512, or AVX2) when the CPU has one (identical results).
  Evt3Decoder(SensorGeometry limits, std::int64_t time_base_us, bool simd = true)
      : width_(limits.width),
        height_(limits.height),
        time_base_us_(time_base_us),
        simd_(simd ? evt3_simd_level() : Evt3Simd::kNone) {}

  static constexpr std::size_t kWordBytes = 2;
  static constexpr std::size_t kMaxEventsPerWord = 12;
  /// Words per SIMD block, and the output room a block needs (12 events a word, plus the
  /// slack of a 16-event store of compressed lanes).
  static constexpr std::size_t kBlockWords = 32;
  static constexpr std::size_t kBlockRoom = kBlockWords * kMaxEventsPerWord + 16;

  /// Decodes whole words of `bytes`; stops early when the output has room for fewer than
  /// kMaxEventsPerWord events. @return bytes consumed. Blocks of 32 words go through the
  /// SIMD decoder where possible; every block it declines (and the tail) through the scalar
  /// loop, which defines the behaviour.
  std::size_t decode(const std::uint8_t* bytes, std::size_t size, DecodeContext& ctx) {
    if (simd_ == Evt3Simd::kNone) return decode_scalar(bytes, size, ctx);
    const std::size_t block_bytes = kBlockWords * kWordBytes;
    std::size_t done = 0;
    while (size - done >= block_bytes && ctx.output.room() >= kBlockRoom) {
      // Behind the last event (a TIME_LOW stepped back with no event since), events are
      // clamped to it: the scalar loop's work, until time catches up.
      if (!have_time_ || t_us_ >= ctx.guard.last_t_us())
        done += block_bytes * decode_blocks_simd(bytes + done, (size - done) / block_bytes, ctx);
      if (size - done < block_bytes || ctx.output.room() < kBlockRoom) break;
      // The SIMD decoder declined the block at `done`.
      const std::uint64_t base = ctx.base_offset;
      ctx.base_offset = base + done;
      decode_scalar(bytes + done, block_bytes, ctx);  // room suffices for the whole block
      ctx.base_offset = base;
      done += block_bytes;
    }
    const std::uint64_t base = ctx.base_offset;
    ctx.base_offset = base + done;
    done += decode_scalar(bytes + done, size - done, ctx);
    ctx.base_offset = base;
    return done;
  }

  /// Decodes whole words of `bytes`; stops early when the output has room for fewer than
  /// kMaxEventsPerWord events. @return bytes consumed.
  ///
  /// ADDR_Y, ADDR_X and TIME_LOW, nearly all words of a stream, are decoded without branches
  /// (mask arithmetic, which compilers do not turn back into branches as they do `?:`): an
  /// event candidate is stored for every word and the output advances only for a valid ADDR_X.
  /// The other word types take a rarely taken, so well predicted, branch to decode_rare().
  /// Kept out of line: inlined into a caller, the loop inherits the caller's live values and
  /// spills its own state to the stack.
  [[gnu::noinline]] std::size_t decode_scalar(const std::uint8_t* bytes, std::size_t size,
                                              DecodeContext& ctx) {
    const std::size_t words = size / kWordBytes;
    Event* out = ctx.output.out;
    Event* const out_end = ctx.output.out_end;
    std::size_t i = 0;
    while (i < words && !have_time_) {  // before the first TIME_HIGH every word is rare
      if (out_end - out < static_cast<std::ptrdiff_t>(kMaxEventsPerWord)) break;
      out = decode_rare(load_le16(bytes + i * kWordBytes), out, ctx, i);
      ++i;
    }
    std::uint32_t y = y_;
    std::uint32_t time_low = time_low_;
    // The time the words say (it may step back) and the last event's: only an event that would
    // lie before the one before it is clamped (and counted).
    std::int64_t t_state = t_us_;
    std::int64_t last_event = ctx.guard.last_t_us();
    std::int64_t high_part = high_part_us_;  // a local: event stores could alias the member
    const std::uint32_t width = width_, height = height_;
    while (i < words) {
      // A chunk of words that fits the output even if every word emitted kMaxEventsPerWord
      // events: no room check inside, which keeps the loop's state in registers.
      const std::size_t room_words = static_cast<std::size_t>(out_end - out) / kMaxEventsPerWord;
      if (room_words == 0) break;
      const std::uint8_t* p = bytes + i * kWordBytes;
      const std::uint8_t* const chunk_end = p + std::min(words - i, room_words) * kWordBytes;
      for (; p < chunk_end; p += kWordBytes) {
        const std::uint32_t w = load_le16(p);
        const std::uint32_t type = w >> 12;
        if (type - 0x3u < 3u && have_time_ && y < height) {
          // Vector words (the common case of dense streams): decoded in place.
          if (type == 0x3) {
            base_x_ = w & 0x7FFu;
            base_polarity_ = static_cast<std::uint8_t>((w >> 11) & 1u);
            continue;
          }
          const std::uint32_t span = type == 0x4 ? 12 : 8;
          std::uint32_t bits = w & ((1u << span) - 1u);
          const std::uint32_t base = base_x_;
          base_x_ = base + span;
          if (base + span > width) [[unlikely]] {
            const std::uint32_t fits = base >= width ? 0u : width - base;
            const std::uint32_t beyond = fits >= 32 ? 0u : bits >> fits;
            if (beyond != 0) {
              ctx.counters.events_outside_sensor += static_cast<unsigned>(std::popcount(beyond));
              ctx.note_problem(ctx.base_offset + static_cast<std::uint64_t>(p - bytes));
            }
            bits &= fits >= 32 ? ~0u : (1u << fits) - 1u;
          }
          if (bits == 0) continue;
          if (t_state < last_event) [[unlikely]]
            last_event = clamp_events(t_state, last_event, std::popcount(bits), ctx,
                                      ctx.base_offset + static_cast<std::uint64_t>(p - bytes));
          else
            last_event = t_state;
          while (bits != 0) {
            store_event(out++, last_event,
                        base + static_cast<std::uint32_t>(std::countr_zero(bits)), y,
                        base_polarity_);
            bits &= bits - 1;
          }
          continue;
        }
        if (((kCommonTypes >> type) & 1u) == 0) [[unlikely]] {
          y_ = y;
          y_valid_ = y < height;
          time_low_ = time_low;
          t_us_ = t_state;
          ctx.guard.set_last_t_us(last_event);
          out = decode_rare(w, out, ctx, static_cast<std::size_t>(p - bytes) / kWordBytes);
          y = y_;
          time_low = time_low_;
          t_state = t_us_;
          last_event = ctx.guard.last_t_us();
          high_part = high_part_us_;
          continue;
        }
        const std::uint32_t payload = w & 0x7FFu;
        const std::uint32_t y_mask = 0u - static_cast<std::uint32_t>(type == 0x0);
        const std::uint32_t low_mask = 0u - static_cast<std::uint32_t>(type == 0x6);
        y = (payload & y_mask) | (y & ~y_mask);
        time_low = ((w & 0xFFFu) & low_mask) | (time_low & ~low_mask);
        t_state = high_part + time_low;
        const std::uint32_t is_x = type == 0x2;
        const std::uint32_t inside =
            static_cast<std::uint32_t>(payload < width) & static_cast<std::uint32_t>(y < height);
        const std::uint32_t emits = is_x & inside;
        std::int64_t t = t_state;
        if (t < last_event) [[unlikely]] {
          t = emits != 0 ? clamp_events(t, last_event, 1, ctx,
                                        ctx.base_offset + static_cast<std::uint64_t>(p - bytes))
                         : last_event;
        }
        store_event(out, t, payload, y, (w >> 11) & 1u);
        last_event = emits != 0 ? t : last_event;
        out += emits;
        if ((is_x & (inside ^ 1u)) != 0) [[unlikely]] {
          ++ctx.counters.events_outside_sensor;
          ctx.note_problem(ctx.base_offset + static_cast<std::uint64_t>(p - bytes));
        }
      }
      i = static_cast<std::size_t>(p - bytes) / kWordBytes;
    }
    y_ = y;
    y_valid_ = y_ < height_;
    time_low_ = time_low;
    if (have_time_) {  // before the first TIME_HIGH there is no time to record
      t_us_ = t_state;
      ctx.guard.set_last_t_us(last_event);
    }
    ctx.output.out = out;
    return i * kWordBytes;
  }

 private:
  static constexpr std::uint32_t kCommonTypes = 1u << 0x0 | 1u << 0x2 | 1u << 0x6;

  /// `events` events at `t_us`, before the last event at `last_us`: they take its time and are
  /// counted, or a step back beyond the tolerance is an error. @return the time they take.
  [[gnu::noinline]] static std::int64_t clamp_events(std::int64_t t_us, std::int64_t last_us,
                                                     int events, DecodeContext& ctx,
                                                     std::uint64_t offset) {
    ctx.guard.set_last_t_us(last_us);
    const std::int64_t t = ctx.guard.admit(t_us, ctx.counters, ctx.file, offset);
    ctx.counters.time_clamped += static_cast<std::uint64_t>(events - 1);
    return t;
  }
  /// The time of `events` events the rare path emits now (the time state, or the last
  /// event's when the state lies before it).
  std::int64_t event_time(int events, DecodeContext& ctx, std::size_t word) const {
    const std::int64_t last = ctx.guard.last_t_us();
    const std::int64_t t =
        t_us_ < last ? clamp_events(t_us_, last, events, ctx, ctx.base_offset + word * kWordBytes)
                     : t_us_;
    ctx.guard.set_last_t_us(t);
    return t;
  }

  /// Writes an event as two 64-bit stores (field by field would be four, and stores are what
  /// limits this loop).
  static void store_event(Event* out, std::int64_t t_us, std::uint32_t x, std::uint32_t y,
                          std::uint32_t polarity) {
    static_assert(std::endian::native == std::endian::little);
    const std::uint64_t tail =
        std::uint64_t{x} | std::uint64_t{y} << 16 | std::uint64_t{polarity} << 32;
    auto* bytes = reinterpret_cast<unsigned char*>(out);
    std::memcpy(bytes, &t_us, sizeof t_us);
    std::memcpy(bytes + 8, &tail, sizeof tail);
  }

  /// Every word type, one word at a time: the path before the first time word and for the
  /// word types decode() does not handle inline.
  Event* decode_rare(std::uint32_t w, Event* out, DecodeContext& ctx, std::size_t i) {
    switch (w >> 12) {
      case 0x0:  // EVT_ADDR_Y
        y_ = w & 0x7FFu;
        y_valid_ = y_ < height_;
        break;
      case 0x2: {  // EVT_ADDR_X: one event
        const std::uint32_t x = w & 0x7FFu;
        if (!have_time_) {
          ++ctx.counters.events_before_time_base;
        } else if (y_valid_ && x < width_) {
          *out++ = Event{event_time(1, ctx, i), static_cast<std::uint16_t>(x),
                         static_cast<std::uint16_t>(y_), static_cast<std::uint8_t>((w >> 11) & 1u)};
        } else {
          ++ctx.counters.events_outside_sensor;
          ctx.note_problem(ctx.base_offset + i * kWordBytes);
        }
        break;
      }
      case 0x3:  // VECT_BASE_X
        base_x_ = w & 0x7FFu;
        base_polarity_ = static_cast<std::uint8_t>((w >> 11) & 1u);
        break;
      case 0x4:  // VECT_12
        out = emit_vector(w & 0xFFFu, 12, out, ctx, i);
        break;
      case 0x5:  // VECT_8
        out = emit_vector(w & 0xFFu, 8, out, ctx, i);
        break;
      case 0x6:  // EVT_TIME_LOW
        time_low_ = w & 0xFFFu;
        if (have_time_) update_time();
        break;
      case 0x8:  // EVT_TIME_HIGH
        on_time_high(w & 0xFFFu, ctx);
        break;
      case 0xA:  // EXT_TRIGGER
        if (have_time_) {
          ctx.output.triggers->push_back(Trigger{t_us_, static_cast<std::uint8_t>((w >> 8) & 0xFu),
                                                 static_cast<std::uint8_t>(w & 1u)});
        }
        break;
      case 0x7:  // CONTINUED_4
      case 0x9:  // padding (seen on some cameras)
      case 0xD:  // IMU
      case 0xE:  // OTHERS (monitoring, ERC counts)
      case 0xF:  // CONTINUED_12
        break;
      default:  // 0x1, 0xB, 0xC are reserved
        ++ctx.counters.invalid_words;
        ctx.note_problem(ctx.base_offset + i * kWordBytes);
        break;
    }
    return out;
  }

  Event* emit_vector(std::uint32_t mask, std::uint32_t width_bits, Event* out, DecodeContext& ctx,
                     std::size_t word) {
    const std::uint32_t base = base_x_;
    base_x_ += width_bits;
    if (!have_time_) [[unlikely]] {
      ctx.counters.events_before_time_base += static_cast<unsigned>(std::popcount(mask));
      return out;
    }
    if (!y_valid_) [[unlikely]] {
      ctx.counters.events_outside_sensor += static_cast<unsigned>(std::popcount(mask));
      return out;
    }
    const auto y = static_cast<std::uint16_t>(y_);
    const std::uint32_t inside = base >= width_ ? 0u
                                 : base + width_bits <= width_
                                     ? mask
                                     : mask & ((1u << (width_ - base)) - 1u);
    ctx.counters.events_outside_sensor += static_cast<unsigned>(std::popcount(mask & ~inside));
    if (inside == 0) return out;
    const std::int64_t t = event_time(std::popcount(inside), ctx, word);
    for (std::uint32_t bits = inside; bits != 0; bits &= bits - 1) {
      const auto bit = static_cast<std::uint32_t>(std::countr_zero(bits));
      *out++ = Event{t, static_cast<std::uint16_t>(base + bit), y, base_polarity_};
    }
    return out;
  }

  void on_time_high(std::uint32_t high, DecodeContext& ctx) {
    ++ctx.counters.time_high_words;
    if (have_time_) {
      // OpenEB's wrap rule: a TIME_HIGH far below the previous one is the 24-bit counter looping.
      // A wrap is never inferred from TIME_LOW.
      if (time_high_ >= high + 2048) loops_ += std::int64_t{1} << 24;
      if (high != time_high_) time_low_ = 0;
    } else {
      time_low_ = 0;
    }
    time_high_ = high;
    have_time_ = true;
    update_time();
  }

  /// The time the words say: it may step back (events after it are clamped, not the time).
  void update_time() {
    high_part_us_ = time_base_us_ + loops_ + (std::int64_t{time_high_} << 12);
    t_us_ = high_part_us_ + time_low_;
  }

  /// Up to `blocks` blocks of kBlockWords words through a block decoder, while the output has
  /// kBlockRoom free. @return the blocks decoded: it stops, with nothing of that block changed,
  /// at the first block holding anything it leaves to the scalar loop.
  std::size_t decode_blocks_simd(const std::uint8_t* words, std::size_t blocks,
                                 DecodeContext& ctx) {
    return simd_ == Evt3Simd::kAvx512 ? decode_blocks_avx512(words, blocks, ctx)
                                      : decode_blocks_avx2(words, blocks, ctx);
  }
  /// The state in force after the last block a block decoder took.
  struct BlockEnd {
    std::uint32_t y, time_low, time_high, x, polarity;
    unsigned time_high_words;  ///< in the blocks taken
    Event* out;                ///< past their events
  };
  void commit_blocks(const BlockEnd& end, DecodeContext& ctx) {
    ctx.counters.time_high_words += end.time_high_words;
    y_ = end.y;
    y_valid_ = y_ < height_;
    time_low_ = end.time_low;
    time_high_ = end.time_high;
    high_part_us_ = time_base_us_ + loops_ + (std::int64_t{time_high_} << 12);
    t_us_ = high_part_us_ + time_low_;
    base_x_ = end.x;
    base_polarity_ = static_cast<std::uint8_t>(end.polarity);
    // Blocks never step back and start at or after the last event: their last event is the
    // last one now.
    if (end.out != ctx.output.out) ctx.guard.set_last_t_us((end.out - 1)->t_us);
    ctx.output.out = end.out;
  }
  /// Every block type the scalar loop decodes (evt3_avx512.cpp).
  std::size_t decode_blocks_avx512(const std::uint8_t* words, std::size_t blocks,
                                   DecodeContext& ctx);
  /// Blocks whose TIME_HIGH words repeat the one in force (evt3_avx2.cpp).
  std::size_t decode_blocks_avx2(const std::uint8_t* words, std::size_t blocks, DecodeContext& ctx);

  std::uint32_t width_;
  std::uint32_t height_;
  std::int64_t time_base_us_;
  Evt3Simd simd_;
  std::uint32_t y_{0};
  bool y_valid_{false};
  std::uint32_t base_x_{0};
  std::uint8_t base_polarity_{0};
  std::uint32_t time_high_{0};
  std::uint32_t time_low_{0};
  std::int64_t loops_{0};
  std::int64_t high_part_us_{0};  // time_base + loops + TIME_HIGH, µs
  bool have_time_{false};
  std::int64_t t_us_{0};
};

/// The time base of EVT 2.0 and 2.1: TIME_HIGH words carry bits 33..6 of a 34-bit counter that
/// wraps after about 4.8 hours; events add 6 low bits.
class Evt2TimeHigh {
 public:
  explicit Evt2TimeHigh(std::int64_t time_base_us) : time_base_us_(time_base_us) {}

  /// Takes a TIME_HIGH value (28 bits). A value far below the previous one is a wrap.
  void update(std::int64_t high, ReadCounters& counters) {
    ++counters.time_high_words;
    if (seen_ && high + (std::int64_t{1} << 27) < high_) loops_ += std::int64_t{1} << 34;
    high_ = high;
    seen_ = true;
    base_us_ = time_base_us_ + loops_ + (high << 6);
  }
  [[nodiscard]] bool seen() const { return seen_; }
  /// @return the time of an event with these 6 low bits.
  [[nodiscard]] std::int64_t time(std::uint64_t low6) const {
    return base_us_ + static_cast<std::int64_t>(low6 & 0x3Fu);
  }

 private:
  std::int64_t time_base_us_;
  std::int64_t high_{0};
  std::int64_t loops_{0};
  std::int64_t base_us_{0};
  bool seen_{false};
};

/// EVT 2.0: 32-bit words, one event each.
class Evt2Decoder {
 public:
  Evt2Decoder(SensorGeometry limits, std::int64_t time_base_us)
      : width_(limits.width), height_(limits.height), time_high_(time_base_us) {}

  static constexpr std::size_t kWordBytes = 4;

  std::size_t decode(const std::uint8_t* bytes, std::size_t size, DecodeContext& ctx) {
    const std::size_t words = std::min(size / kWordBytes, ctx.output.room());
    Event* out = ctx.output.out;
    last_t_us_ = ctx.guard.last_t_us();
    std::size_t i = 0;
    for (; i < words; ++i) {
      const std::uint32_t w = load_le32(bytes + i * kWordBytes);
      const std::uint32_t type = w >> 28;
      if (type <= 1) [[likely]] {  // CD_OFF, CD_ON
        if (!time_high_.seen()) [[unlikely]] {
          ++ctx.counters.events_before_time_base;
          continue;
        }
        const std::uint32_t x = (w >> 11) & 0x7FFu;
        const std::uint32_t y = w & 0x7FFu;
        if (x < width_ && y < height_) [[likely]] {
          *out++ = Event{event_time(w, ctx, i), static_cast<std::uint16_t>(x),
                         static_cast<std::uint16_t>(y), static_cast<std::uint8_t>(type)};
        } else {
          ++ctx.counters.events_outside_sensor;
          ctx.note_problem(ctx.base_offset + i * kWordBytes);
        }
        continue;
      }
      switch (type) {
        case 0x8:  // EVT_TIME_HIGH: timestamp bits 33..6
          time_high_.update(w & 0x0FFFFFFFu, ctx.counters);
          break;
        case 0xA:  // EXT_TRIGGER
          if (time_high_.seen()) {
            ctx.output.triggers->push_back(Trigger{event_time(w, ctx, i),
                                                   static_cast<std::uint8_t>((w >> 8) & 0x1Fu),
                                                   static_cast<std::uint8_t>(w & 1u)});
          }
          break;
        case 0xD:  // IMU_EVT, followed by CONTINUED words
        case 0xE:  // OTHERS
        case 0xF:  // CONTINUED
          break;
        default:
          ++ctx.counters.invalid_words;
          ctx.note_problem(ctx.base_offset + i * kWordBytes);
          break;
      }
    }
    ctx.output.out = out;
    ctx.guard.set_last_t_us(last_t_us_);
    return i * kWordBytes;
  }

 private:
  // The guard's check, inlined on a local copy of the last time (the guard is synchronised on
  // the slow path and at the end of each call).
  std::int64_t event_time(std::uint32_t w, DecodeContext& ctx, std::size_t word) {
    const std::int64_t t = time_high_.time(w >> 22);
    if (t >= last_t_us_) [[likely]] {
      last_t_us_ = t;
      return t;
    }
    ctx.guard.set_last_t_us(last_t_us_);
    last_t_us_ = ctx.guard.admit(t, ctx.counters, ctx.file, ctx.base_offset + word * kWordBytes);
    return last_t_us_;
  }

  std::uint32_t width_;
  std::uint32_t height_;
  Evt2TimeHigh time_high_;
  std::int64_t last_t_us_{TimeGuard::kNoTime};
};

/// EVT 2.1: 64-bit words, up to 32 events each (a row segment of 32 pixels).
class Evt21Decoder {
 public:
  /// @param legacy_order true for the IMX636 byte order (fields in the low 32 bits, valid mask
  /// in the high 32 bits of the little-endian 64-bit word).
  Evt21Decoder(SensorGeometry limits, std::int64_t time_base_us, bool legacy_order)
      : width_(limits.width),
        height_(limits.height),
        legacy_order_(legacy_order),
        time_high_(time_base_us) {}

  static constexpr std::size_t kWordBytes = 8;
  static constexpr std::size_t kMaxEventsPerWord = 32;

  /// @return the logical 64-bit word (type in bits 63..60, valid mask in bits 31..0).
  static std::uint64_t logical_word(const std::uint8_t* p, bool legacy_order) {
    const std::uint64_t raw = load_le64(p);
    return legacy_order ? (raw << 32 | raw >> 32) : raw;
  }

  std::size_t decode(const std::uint8_t* bytes, std::size_t size, DecodeContext& ctx) {
    const std::size_t words = size / kWordBytes;
    Event* out = ctx.output.out;
    Event* const out_end = ctx.output.out_end;
    std::size_t i = 0;
    for (; i < words && out_end - out >= static_cast<std::ptrdiff_t>(kMaxEventsPerWord); ++i) {
      const std::uint64_t w = logical_word(bytes + i * kWordBytes, legacy_order_);
      const auto type = static_cast<std::uint32_t>(w >> 60);
      switch (type) {
        case 0x0:
        case 0x1: {
          auto mask = static_cast<std::uint32_t>(w);
          if (!time_high_.seen()) {
            ctx.counters.events_before_time_base += static_cast<unsigned>(std::popcount(mask));
            break;
          }
          const auto x0 = static_cast<std::uint32_t>((w >> 43) & 0x7FFu);
          const auto y = static_cast<std::uint32_t>((w >> 32) & 0x7FFu);
          const std::int64_t t = checked_time(w, ctx, i);
          if (y >= height_) {
            ctx.counters.events_outside_sensor += static_cast<unsigned>(std::popcount(mask));
            break;
          }
          while (mask != 0) {
            const auto bit = static_cast<std::uint32_t>(std::countr_zero(mask));
            if (x0 + bit < width_) {
              *out++ = Event{t, static_cast<std::uint16_t>(x0 + bit), static_cast<std::uint16_t>(y),
                             static_cast<std::uint8_t>(type)};
            } else {
              ++ctx.counters.events_outside_sensor;
            }
            mask &= mask - 1;
          }
          break;
        }
        case 0x8:
          time_high_.update(static_cast<std::int64_t>((w >> 32) & 0x0FFFFFFFu), ctx.counters);
          break;
        case 0xA:
          if (time_high_.seen()) {
            ctx.output.triggers->push_back(Trigger{checked_time(w, ctx, i),
                                                   static_cast<std::uint8_t>((w >> 40) & 0x1Fu),
                                                   static_cast<std::uint8_t>((w >> 32) & 1u)});
          }
          break;
        case 0xE:
        case 0xF:
          break;
        default:
          ++ctx.counters.invalid_words;
          ctx.note_problem(ctx.base_offset + i * kWordBytes);
          break;
      }
    }
    ctx.output.out = out;
    return i * kWordBytes;
  }

 private:
  std::int64_t checked_time(std::uint64_t w, DecodeContext& ctx, std::size_t word) {
    return ctx.guard.admit(time_high_.time(w >> 54), ctx.counters, ctx.file,
                           ctx.base_offset + word * kWordBytes);
  }

  std::uint32_t width_;
  std::uint32_t height_;
  bool legacy_order_;
  Evt2TimeHigh time_high_;
};

}  // namespace evmocap::io::detail
