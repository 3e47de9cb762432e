#pragma once

/// @file
/// @brief Streaming readers for every event file format: batches in time order, constant memory.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <evmocap/io/byte_reader.hpp>
#include <evmocap/io/file_format.hpp>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace evmocap::io {

/// @brief What a file says about itself, known once the reader is open.
struct FileInfo {
  FileFormat format{FileFormat::kText};         ///< the container/encoding
  std::optional<SensorGeometry> geometry{};     ///< sensor size, when the file states or implies it
  std::string camera{};                         ///< sensor, chip, plugin or source name, if stated
  std::string recording_date{};                 ///< wall-clock date from the header, if stated
  std::optional<std::int64_t> start_time_us{};  ///< first time the file declares (header), if any
  std::string topic{};                          ///< ROS topic read (bags only)
  std::string encoding{};                       ///< ROS payload encoding (evt3, libcaer, ...)
  /// Header entries as the file spells them, for display.
  std::vector<std::pair<std::string, std::string>> header{};
};

/// @brief What was skipped or repaired while reading; reported by `evmocap info`.
struct ReadCounters {
  std::uint64_t events_outside_sensor{0};    ///< events whose pixel lies outside the geometry
  std::uint64_t invalid_words{0};            ///< reserved or undecodable words/records, skipped
  std::uint64_t events_before_time_base{0};  ///< EVT events before the first time word
  std::uint64_t time_clamped{0};             ///< events moved forward to keep time non-decreasing
  std::uint64_t time_reordered{0};  ///< events put back in time order (ReaderOptions::reorder_us)
  /// The most an event lay behind the newest before it, us, of those clamped or put back in
  /// order: how far out of order the file is.
  std::uint64_t largest_backward_step_us{0};
  std::uint64_t timestamp_resets{0};  ///< sensor timestamp resets rebased (AEDAT 2/3)
  std::uint64_t time_high_words{0};   ///< EVT TIME_HIGH words seen
  std::uint64_t packets{0};           ///< event packets/messages read
  std::uint64_t other_packets{0};     ///< packets/messages of other streams, skipped
  std::uint64_t frame_packets{0};     ///< AEDAT 4 frame packets skipped
  std::uint64_t imu_packets{0};       ///< AEDAT 4 IMU packets skipped
  std::uint64_t trigger_packets{0};   ///< AEDAT 4 trigger packets read
  std::optional<std::uint64_t> first_problem_offset{};  ///< byte offset of the first skip

  /// @return total events and words dropped (not counting repairs).
  [[nodiscard]] std::uint64_t dropped() const {
    return events_outside_sensor + invalid_words + events_before_time_base;
  }
};

/// @brief One batch handed out by a reader: a view valid until the next call to next().
struct EventBatchView {
  EventSpan events{};                   ///< events, time non-decreasing across all batches
  std::span<const Trigger> triggers{};  ///< external triggers in this stretch of the file
};

/// @brief Options common to all readers.
struct ReaderOptions {
  /// Maximum events per batch (> 0).
  std::size_t batch_events{1u << 16};
  /// Backward time steps up to this many µs are clamped (and counted); larger ones are a
  /// FormatError (or, in AEDAT 2/3, a counted timestamp reset). The default covers an EVT 3
  /// TIME_HIGH stepping back by one unit (4096 µs), which real sensors do.
  std::int64_t max_backward_step_us{10000};
  /// Events up to this many µs behind the newest before them are put back in time order (kept
  /// back that long, then sorted, stably) instead of clamped: a file written out of order, such
  /// as frame by frame. 0: clamped. Not for Prophesee RAW files or EVT 3.0 messages in ROS bags
  /// (ConfigError; see can_reorder), whose decoders keep time in order as they go. Triggers are
  /// passed on as read.
  std::int64_t reorder_us{0};
  /// ROS bags: the topic to read; empty reads the first topic with an event message type.
  std::string topic{};
  /// Overrides the sensor geometry the file states (or supplies one it does not state).
  std::optional<SensorGeometry> geometry{};
  /// Forces a format instead of detecting it.
  std::optional<FileFormat> format{};
  /// Use vectorised decoders where the CPU has them (AVX-512 or AVX2 for EVT 3.0, SSE2 for
  /// text lines). The events are the same either way; false is for comparison and debugging.
  bool simd{true};
  /// AEDAT 4 (LZ4 or ZSTD): decompress the next few packets on a helper thread while the
  /// events of earlier ones are handed out, on machines with more than one core. The events,
  /// counts and errors are the same either way, in the same order.
  bool decompress_ahead{true};
};

/// @brief A streaming reader. Formats implement it; batch granularity makes the virtual call
/// irrelevant to throughput.
class EventReader {
 public:
  virtual ~EventReader() = default;
  EventReader(const EventReader&) = delete;
  EventReader& operator=(const EventReader&) = delete;

  /// @brief The next batch, or nullopt at the end of the file. A batch may hold only triggers.
  /// @throws FormatError (with file and byte offset) on content that cannot be decoded.
  [[nodiscard]] virtual std::optional<EventBatchView> next() = 0;

  /// @return what the file says about itself.
  [[nodiscard]] const FileInfo& info() const { return info_; }
  /// @return skip and repair counts so far.
  [[nodiscard]] const ReadCounters& counters() const { return counters_; }
  /// @return bytes of the file consumed so far (for progress).
  [[nodiscard]] virtual std::uint64_t bytes_consumed() const = 0;
  /// @return file size in bytes.
  [[nodiscard]] virtual std::uint64_t bytes_total() const = 0;

 protected:
  EventReader() = default;
  FileInfo info_{};
  ReadCounters counters_{};
};

/// @brief Opens an event file of any supported format (detected from its content).
/// @throws IoError when the file cannot be read; FormatError when it is empty, of an unknown
/// format, or its header is invalid.
[[nodiscard]] std::unique_ptr<EventReader> open_event_reader(const std::filesystem::path& path,
                                                             const ReaderOptions& options = {});

/// @brief Opens a reader over bytes already in memory (fuzzing, tests, embedding).
[[nodiscard]] std::unique_ptr<EventReader> open_event_reader(ByteReader bytes,
                                                             const ReaderOptions& options = {});

/// @brief Reads a whole file into memory (tests and small files only).
struct EventRecording {
  FileInfo info{};
  ReadCounters counters{};
  EventBuffer events{};
  std::vector<Trigger> triggers{};
};
[[nodiscard]] EventRecording read_all_events(const std::filesystem::path& path,
                                             const ReaderOptions& options = {});

}  // namespace evmocap::io
