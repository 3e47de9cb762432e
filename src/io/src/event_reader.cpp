#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>
#include <string>

#include "detail/readers.hpp"

namespace evmocap::io {
namespace {

constexpr std::size_t kDetectionBytes = 4096;

FileFormat resolve_format(ByteReader& bytes, const ReaderOptions& options) {
  if (options.format) return *options.format;
  if (bytes.size() == 0) bytes.fail("empty file", 0);
  const std::optional<FileFormat> format = detect_format(bytes.peek(kDetectionBytes), bytes.path());
  if (!format) {
    bytes.fail("unknown event file format (no known magic number or header)", 0);
  }
  return *format;
}

std::unique_ptr<EventReader> dispatch(ByteReader bytes, const ReaderOptions& options,
                                      FileFormat format) {
  if (bytes.size() == 0) bytes.fail("empty file", 0);
  switch (format) {
    case FileFormat::kEvt2:
    case FileFormat::kEvt21:
    case FileFormat::kEvt3:
      return detail::open_raw_reader(std::move(bytes), options, format);
    case FileFormat::kText:
      return detail::open_text_reader(std::move(bytes), options);
    case FileFormat::kDat:
      return detail::open_dat_reader(std::move(bytes), options);
    case FileFormat::kAedat2:
      return detail::open_aedat2_reader(std::move(bytes), options);
    case FileFormat::kAedat3:
      return detail::open_aedat3_reader(std::move(bytes), options);
    case FileFormat::kAedat4:
      return detail::open_aedat4_reader(std::move(bytes), options);
    case FileFormat::kRosbag1:
      return detail::open_rosbag1_reader(std::move(bytes), options);
    case FileFormat::kRosbag2Mcap:
      return detail::open_mcap_reader(std::move(bytes), options);
    case FileFormat::kRosbag2Sqlite:
      return detail::open_rosbag2_sqlite_reader(std::move(bytes), options);
  }
  throw FormatError("unsupported format", bytes.name());
}

}  // namespace

std::unique_ptr<EventReader> open_event_reader(const std::filesystem::path& path,
                                               const ReaderOptions& options) {
  ByteReader bytes = ByteReader::open_file(path);
  const FileFormat format = resolve_format(bytes, options);
  return detail::reorder_events(dispatch(std::move(bytes), options, format), options);
}

std::unique_ptr<EventReader> open_event_reader(ByteReader bytes, const ReaderOptions& options) {
  const FileFormat format = resolve_format(bytes, options);
  return detail::reorder_events(dispatch(std::move(bytes), options, format), options);
}

EventRecording read_all_events(const std::filesystem::path& path, const ReaderOptions& options) {
  const std::unique_ptr<EventReader> reader = open_event_reader(path, options);
  EventRecording recording;
  while (const auto batch = reader->next()) {
    recording.events.insert(recording.events.end(), batch->events.begin(), batch->events.end());
    recording.triggers.insert(recording.triggers.end(), batch->triggers.begin(),
                              batch->triggers.end());
  }
  recording.info = reader->info();
  recording.counters = reader->counters();
  return recording;
}

}  // namespace evmocap::io
