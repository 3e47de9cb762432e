#pragma once

/// @file
/// @brief Writers for text, EVT 2.0, EVT 3.0, DAT, AEDAT 2.0 and AEDAT 4.0 (LZ4). A round trip
/// through any of them and the matching reader gives back every event exactly.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/io/file_format.hpp>
#include <filesystem>
#include <memory>
#include <span>
#include <string>

namespace evmocap::io {

/// @brief Options for open_event_writer().
struct WriterOptions {
  /// Sensor size; every event must lie inside it. Required by every format but text.
  std::optional<SensorGeometry> geometry{};
  /// Text: seconds with 6 decimals (RPG datasets) or integer microseconds.
  bool text_microseconds{false};
  /// Text: write "width height" as the first line (the rpg_e2vid convention).
  bool text_geometry_line{false};
  /// AEDAT 4: events per packet (> 0).
  std::size_t aedat4_packet_events{16384};
  /// AEDAT 4: LZ4 high compression (smaller, slower to write, same speed to read).
  bool aedat4_lz4_high{false};
  /// Camera name stored where the format has a field for it.
  std::string camera{"evmocap"};
  /// Recording date stored where the format has a field for it (free text); empty: none.
  std::string recording_date{};
};

/// @brief A streaming event writer. Output goes to a temporary file next to the target and is
/// moved into place by close(); a writer destroyed without close() removes it.
class EventWriter {
 public:
  virtual ~EventWriter() = default;
  EventWriter(const EventWriter&) = delete;
  EventWriter& operator=(const EventWriter&) = delete;

  /// @brief Queues external triggers; they are written among the events in time order (formats
  /// without triggers count and drop them: see triggers_dropped()).
  virtual void write_triggers(std::span<const Trigger> triggers);
  /// @brief Appends events, in non-decreasing time continuing the previous calls.
  /// @throws ConfigError for events out of time order, outside the sensor, or beyond what the
  /// format can represent.
  virtual void write(EventSpan events) = 0;
  /// @brief Writes what is pending and moves the file into place. @throws IoError.
  virtual void close() = 0;

  [[nodiscard]] std::uint64_t events_written() const { return events_written_; }
  /// @return bytes of output produced so far (header included).
  [[nodiscard]] virtual std::uint64_t bytes_written() const = 0;
  [[nodiscard]] std::uint64_t triggers_written() const { return triggers_written_; }
  [[nodiscard]] std::uint64_t triggers_dropped() const { return triggers_dropped_; }

 protected:
  EventWriter() = default;
  std::uint64_t events_written_{0};
  std::uint64_t triggers_written_{0};
  std::uint64_t triggers_dropped_{0};
};

/// @return true when open_event_writer() can write `format`.
[[nodiscard]] bool can_write(FileFormat format);

/// @brief Opens a writer. @throws ConfigError when the format cannot be written or the options
/// do not fit it (e.g. no geometry); IoError when the file cannot be created.
[[nodiscard]] std::unique_ptr<EventWriter> open_event_writer(const std::filesystem::path& path,
                                                             FileFormat format,
                                                             const WriterOptions& options);

}  // namespace evmocap::io
