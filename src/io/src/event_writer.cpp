// The writer factory, the shared base, and the text, EVT 2.0, EVT 3.0 and DAT writers.

#include <algorithm>
#include <charconv>
#include <evmocap/core/error.hpp>
#include <evmocap/core/version.hpp>
#include <evmocap/io/bytes.hpp>
#include <evmocap/io/event_writer.hpp>
#include <string>

#include "detail/writer_base.hpp"

namespace evmocap::io {

void EventWriter::write_triggers(std::span<const Trigger> triggers) {
  triggers_dropped_ += triggers.size();
}

namespace detail {

std::unique_ptr<EventWriter> open_aedat2_writer(const std::filesystem::path& path,
                                                const WriterOptions& options);
std::unique_ptr<EventWriter> open_aedat4_writer(const std::filesystem::path& path,
                                                const WriterOptions& options);

WriterBase::WriterBase(const std::filesystem::path& path, const WriterOptions& options,
                       std::string format, SensorGeometry limits, bool keeps_triggers)
    : out_(path), options_(options), format_(std::move(format)), keeps_triggers_(keeps_triggers) {
  if (!options.geometry) {
    throw ConfigError("geometry", format_ + " files need the sensor size", out_.name());
  }
  geometry_ = *options.geometry;
  if (geometry_.width == 0 || geometry_.height == 0 || geometry_.width > limits.width ||
      geometry_.height > limits.height) {
    throw ConfigError("geometry",
                      format_ + " holds sensors up to " + std::to_string(limits.width) + "x" +
                          std::to_string(limits.height) + ", not " +
                          std::to_string(geometry_.width) + "x" + std::to_string(geometry_.height),
                      out_.name());
  }
}

void WriterBase::write_triggers(std::span<const Trigger> triggers) {
  if (!keeps_triggers_) {
    triggers_dropped_ += triggers.size();
    return;
  }
  for (const Trigger& t : triggers) {
    // Trigger streams of some formats are not ordered against the events: keep them ordered.
    const auto at = std::upper_bound(pending_triggers_.begin(), pending_triggers_.end(), t.t_us,
                                     [](std::int64_t v, const Trigger& p) { return v < p.t_us; });
    pending_triggers_.insert(at, t);
  }
}

void WriterBase::close() {
  ensure_header(pending_triggers_.empty() ? 0 : pending_triggers_.front().t_us);
  flush_triggers(std::numeric_limits<std::int64_t>::max(),
                 [this](const Trigger& t) { emit_trigger(t); });
  out_.commit();
}

void WriterBase::check(EventSpan events) {
  std::int64_t last = last_t_us_;
  for (std::size_t i = 0; i < events.size(); ++i) {
    const Event& e = events[i];
    if (e.t_us < last) {
      throw ConfigError("events",
                        "event " + std::to_string(events_written_ + i) + " goes back in time (" +
                            std::to_string(e.t_us) + " us after " + std::to_string(last) + " us)",
                        out_.name());
    }
    if (!geometry_.contains(e.x, e.y)) {
      throw ConfigError("events",
                        "event " + std::to_string(events_written_ + i) + " at (" +
                            std::to_string(e.x) + ", " + std::to_string(e.y) +
                            ") lies outside the " + std::to_string(geometry_.width) + "x" +
                            std::to_string(geometry_.height) + " sensor",
                        out_.name());
    }
    if (e.polarity > 1) {
      throw ConfigError("events",
                        "event " + std::to_string(events_written_ + i) + " has polarity " +
                            std::to_string(e.polarity),
                        out_.name());
    }
    last = e.t_us;
  }
  last_t_us_ = last;
}

namespace {

std::string header_date_line(const WriterOptions& options, std::string_view prefix,
                             std::string_view key) {
  if (options.recording_date.empty()) return {};
  return std::string(prefix) + std::string(key) + options.recording_date + "\n";
}

// ---------------------------------------------------------------------------------------------
// Text: "t x y p" lines.
class TextWriter final : public EventWriter {
 public:
  TextWriter(const std::filesystem::path& path, const WriterOptions& options)
      : out_(path), microseconds_(options.text_microseconds) {
    if (options.text_geometry_line) {
      if (!options.geometry)
        throw ConfigError("geometry", "the text geometry line needs the sensor size");
      out_.write(std::to_string(options.geometry->width) + " " +
                 std::to_string(options.geometry->height) + "\n");
    }
    geometry_ = options.geometry;
  }

  void write(EventSpan events) override {
    for (std::size_t i = 0; i < events.size(); ++i) {
      const Event& e = events[i];
      if (e.t_us < last_t_us_) {
        throw ConfigError("events",
                          "event " + std::to_string(events_written_ + i) + " goes back in time",
                          out_.name());
      }
      if (geometry_ && !geometry_->contains(e.x, e.y)) {
        throw ConfigError(
            "events", "event " + std::to_string(events_written_ + i) + " lies outside the sensor",
            out_.name());
      }
      last_t_us_ = e.t_us;
      char* p = reinterpret_cast<char*>(out_.reserve(48));
      char* const start = p;
      p = write_time(p, e.t_us);
      *p++ = ' ';
      p = std::to_chars(p, p + 6, e.x).ptr;
      *p++ = ' ';
      p = std::to_chars(p, p + 6, e.y).ptr;
      *p++ = ' ';
      *p++ = e.polarity == kOn ? '1' : '0';
      *p++ = '\n';
      shrink(static_cast<std::size_t>(p - start));
    }
    events_written_ += events.size();
  }

  void close() override { out_.commit(); }
  [[nodiscard]] std::uint64_t bytes_written() const override { return out_.offset(); }

 private:
  char* write_time(char* p, std::int64_t t_us) const {
    if (microseconds_) return std::to_chars(p, p + 24, t_us).ptr;
    std::uint64_t magnitude =
        t_us < 0 ? static_cast<std::uint64_t>(-(t_us + 1)) + 1u : static_cast<std::uint64_t>(t_us);
    if (t_us < 0) *p++ = '-';
    p = std::to_chars(p, p + 20, magnitude / 1000000u).ptr;
    *p++ = '.';
    std::uint64_t fraction = magnitude % 1000000u;
    for (int i = 5; i >= 0; --i) {
      p[i] = static_cast<char>('0' + fraction % 10);
      fraction /= 10;
    }
    return p + 6;
  }
  // reserve() handed out 48 bytes; give back what a line did not use.
  void shrink(std::size_t used) { out_.unreserve(48 - used); }

  ByteWriter out_;
  bool microseconds_;
  std::optional<SensorGeometry> geometry_;
  std::int64_t last_t_us_{std::numeric_limits<std::int64_t>::min()};
};

// ---------------------------------------------------------------------------------------------
// Prophesee RAW header shared by EVT 2.0 and 3.0.
std::string raw_header(const WriterOptions& options, const char* evt, const char* format,
                       std::int64_t time_base_us) {
  const SensorGeometry g = *options.geometry;
  std::string h = "% camera_integrator_name " + options.camera + "\n";
  h += header_date_line(options, "% ", "date ");
  h += std::string("% evt ") + evt + "\n";
  h += std::string("% format ") + format + ";height=" + std::to_string(g.height) +
       ";width=" + std::to_string(g.width) + "\n";
  h += "% geometry " + std::to_string(g.width) + "x" + std::to_string(g.height) + "\n";
  h += std::string("% generator evmocap ") + kVersionString + "\n";
  if (time_base_us != 0) h += "% time_base_us " + std::to_string(time_base_us) + "\n";
  h += "% end\n";
  return h;
}

// ---------------------------------------------------------------------------------------------
// EVT 3.0: 16-bit words; rows and vectors of up to 12 pixels share time and row words.
class Evt3Writer final : public WriterBase {
 public:
  Evt3Writer(const std::filesystem::path& path, const WriterOptions& options)
      : WriterBase(path, options, "EVT 3.0", SensorGeometry{2048, 2048}, true) {}

  void write(EventSpan events) override {
    check(events);
    if (!events.empty()) ensure_header(events.front().t_us);
    std::size_t i = 0;
    while (i < events.size()) {
      const Event& first = events[i];
      flush_triggers(first.t_us, [this](const Trigger& t) { emit_trigger(t); });
      set_time(first.t_us);
      if (first.y != y_) {
        word(static_cast<std::uint16_t>(0x0000u | first.y));  // EVT_ADDR_Y
        y_ = first.y;
      }
      // A run of same-time, same-row, same-polarity events with rising x fits vector words.
      std::size_t j = i + 1;
      while (j < events.size() && events[j].t_us == first.t_us && events[j].y == first.y &&
             events[j].polarity == first.polarity && events[j].x > events[j - 1].x &&
             events[j].x - first.x < 36) {
        ++j;
      }
      if (j - i >= 3) {
        word(static_cast<std::uint16_t>(0x3000u | std::uint32_t{first.polarity} << 11 |
                                        first.x));  // VECT_BASE_X
        std::uint32_t base = first.x;
        std::size_t k = i;
        while (k < j) {
          std::uint32_t mask = 0;
          while (k < j && events[k].x < base + 12) mask |= 1u << (events[k++].x - base);
          word(static_cast<std::uint16_t>(0x4000u | mask));  // VECT_12
          base += 12;
        }
      } else {
        for (std::size_t k = i; k < j; ++k) {
          word(static_cast<std::uint16_t>(0x2000u | std::uint32_t{events[k].polarity} << 11 |
                                          events[k].x));  // EVT_ADDR_X
        }
      }
      i = j;
    }
    events_written_ += events.size();
  }

 private:
  void write_header(std::int64_t first_t_us) override {
    base_us_ = counter_base(first_t_us, 24);
    out_.write(raw_header(options_, "3.0", "EVT3", base_us_));
  }

  void word(std::uint16_t w) { store_le16(out_.reserve(2), w); }

  void emit_trigger(const Trigger& t) override {
    ensure_header(t.t_us);
    set_time(std::max(t.t_us, time_us_));
    word(static_cast<std::uint16_t>(0xA000u | (t.channel & 0xFu) << 8 | (t.value & 1u)));
  }

  void set_time(std::int64_t t_us) {
    const std::int64_t relative = t_us - base_us_;
    const std::int64_t high = relative >> 12;
    const auto low = static_cast<std::uint32_t>(relative & 0xFFF);
    if (!have_time_ || high != high_) {
      // Step the 12-bit TIME_HIGH forward by less than 2048 at a time so that the reader's wrap
      // rule (a drop of 2048 or more is a loop) sees every loop of the counter.
      std::int64_t h = have_time_ ? high_ : high;
      do {
        if (have_time_ && high - h > 1024)
          h += 1024;
        else
          h = high;
        word(static_cast<std::uint16_t>(0x8000u | static_cast<std::uint32_t>(h & 0xFFF)));
        have_time_ = true;
      } while (h != high);
      high_ = high;
      low_ = std::numeric_limits<std::uint32_t>::max();
    }
    if (low != low_) {
      word(static_cast<std::uint16_t>(0x6000u | low));  // EVT_TIME_LOW
      low_ = low;
    }
    time_us_ = t_us;
  }

  std::int64_t base_us_{0};
  bool have_time_{false};
  std::int64_t high_{0};
  std::uint32_t low_{0};
  std::int64_t time_us_{std::numeric_limits<std::int64_t>::min()};
  std::uint32_t y_{0xFFFFu};
};

// ---------------------------------------------------------------------------------------------
// EVT 2.0: 32-bit words, a TIME_HIGH word per 64 µs.
class Evt2Writer final : public WriterBase {
 public:
  Evt2Writer(const std::filesystem::path& path, const WriterOptions& options)
      : WriterBase(path, options, "EVT 2.0", SensorGeometry{2048, 2048}, true) {}

  void write(EventSpan events) override {
    check(events);
    if (!events.empty()) ensure_header(events.front().t_us);
    for (const Event& e : events) {
      flush_triggers(e.t_us, [this](const Trigger& t) { emit_trigger(t); });
      const std::uint32_t lsb = set_time(e.t_us);
      store_le32(out_.reserve(4), static_cast<std::uint32_t>(e.polarity) << 28 | lsb << 22 |
                                      std::uint32_t{e.x} << 11 | e.y);
    }
    events_written_ += events.size();
  }

 private:
  void write_header(std::int64_t first_t_us) override {
    base_us_ = counter_base(first_t_us, 34);
    out_.write(raw_header(options_, "2.0", "EVT2", base_us_));
  }

  void emit_trigger(const Trigger& t) override {
    ensure_header(t.t_us);
    const std::uint32_t lsb = set_time(std::max(t.t_us, time_us_));
    store_le32(out_.reserve(4),
               0xA0000000u | lsb << 22 | (t.channel & 0x1Fu) << 8 | (t.value & 1u));
  }

  /// Emits TIME_HIGH words as needed. @return the 6 low bits of the time.
  std::uint32_t set_time(std::int64_t t_us) {
    const std::int64_t relative = t_us - base_us_;
    const std::int64_t high = relative >> 6;
    if (!have_time_ || high != high_) {
      // Stay below the reader's wrap threshold (a drop of 2^27) for long gaps.
      std::int64_t h = have_time_ ? high_ : high;
      do {
        if (have_time_ && high - h > (std::int64_t{1} << 26))
          h += std::int64_t{1} << 26;
        else
          h = high;
        store_le32(out_.reserve(4), 0x80000000u | static_cast<std::uint32_t>(h & 0x0FFFFFFF));
        have_time_ = true;
      } while (h != high);
      high_ = high;
    }
    time_us_ = t_us;
    return static_cast<std::uint32_t>(relative & 0x3F);
  }

  std::int64_t base_us_{0};
  bool have_time_{false};
  std::int64_t high_{0};
  std::int64_t time_us_{std::numeric_limits<std::int64_t>::min()};
};

// ---------------------------------------------------------------------------------------------
// DAT: header, type 0x0C (CD) and size 8, then {u32 t, u32 x | y << 14 | p << 28}.
class DatWriter final : public WriterBase {
 public:
  DatWriter(const std::filesystem::path& path, const WriterOptions& options)
      : WriterBase(path, options, "DAT", SensorGeometry{16384, 16384}, false) {}

  void write(EventSpan events) override {
    check(events);
    if (!events.empty()) ensure_header(events.front().t_us);
    for (const Event& e : events) {
      // The reader unwraps the 32-bit counter when it drops by more than 2^31.
      if (e.t_us - last_written_ >= (std::int64_t{1} << 31)) {
        throw ConfigError("events",
                          "DAT cannot hold a gap of 2^31 us (35.8 min) or more between events",
                          out_.name());
      }
      std::uint8_t* r = out_.reserve(8);
      store_le32(r, static_cast<std::uint32_t>((e.t_us - base_us_) & 0xFFFFFFFF));
      store_le32(r + 4,
                 std::uint32_t{e.x} | std::uint32_t{e.y} << 14 | std::uint32_t{e.polarity} << 28);
      last_written_ = e.t_us;
    }
    events_written_ += events.size();
  }

 private:
  void write_header(std::int64_t first_t_us) override {
    base_us_ = counter_base(first_t_us, 32);
    last_written_ = first_t_us;
    std::string h = "% Data file containing CD events.\n% Version 2\n";
    h += header_date_line(options_, "% ", "Date ");
    h += "% Height " + std::to_string(geometry_.height) + "\n";
    h += "% Width " + std::to_string(geometry_.width) + "\n";
    if (base_us_ != 0) h += "% time_base_us " + std::to_string(base_us_) + "\n";
    out_.write(h);
    const std::uint8_t type_and_size[2] = {0x0C, 8};
    out_.write(type_and_size, 2);
  }

  std::int64_t base_us_{0};
  std::int64_t last_written_{0};
};

}  // namespace
}  // namespace detail

bool can_write(FileFormat format) {
  switch (format) {
    case FileFormat::kText:
    case FileFormat::kEvt2:
    case FileFormat::kEvt3:
    case FileFormat::kDat:
    case FileFormat::kAedat2:
    case FileFormat::kAedat4:
      return true;
    default:
      return false;
  }
}

std::unique_ptr<EventWriter> open_event_writer(const std::filesystem::path& path, FileFormat format,
                                               const WriterOptions& options) {
  switch (format) {
    case FileFormat::kText:
      return std::make_unique<detail::TextWriter>(path, options);
    case FileFormat::kEvt2:
      return std::make_unique<detail::Evt2Writer>(path, options);
    case FileFormat::kEvt3:
      return std::make_unique<detail::Evt3Writer>(path, options);
    case FileFormat::kDat:
      return std::make_unique<detail::DatWriter>(path, options);
    case FileFormat::kAedat2:
      return detail::open_aedat2_writer(path, options);
    case FileFormat::kAedat4:
      return detail::open_aedat4_writer(path, options);
    default:
      throw ConfigError("format", "cannot write " + std::string(describe(format)) +
                                      " (writable: text, evt2, evt3, dat, aedat2, aedat4)");
  }
}

}  // namespace evmocap::io
