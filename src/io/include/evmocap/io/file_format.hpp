#pragma once

/// @file
/// @brief The event file formats evmocap reads and writes, and how a file's format is detected.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string_view>

namespace evmocap::io {

/// @brief Every event file format evmocap knows.
enum class FileFormat {
  kText,           ///< "t x y p" lines
  kAedat2,         ///< jAER AEDAT 2.0
  kAedat3,         ///< cAER AEDAT 3.1
  kAedat4,         ///< DV AEDAT 4.0
  kEvt2,           ///< Prophesee RAW, EVT 2.0
  kEvt21,          ///< Prophesee RAW, EVT 2.1
  kEvt3,           ///< Prophesee RAW, EVT 3.0
  kDat,            ///< Prophesee .dat (decoded CD events)
  kRosbag1,        ///< ROS 1 bag v2.0
  kRosbag2Sqlite,  ///< ROS 2 bag, sqlite3 storage (.db3)
  kRosbag2Mcap,    ///< ROS 2 bag, MCAP storage (.mcap)
};

/// @return the short machine name of a format: text, aedat2, aedat3, aedat4, evt2, evt21, evt3,
/// dat, rosbag1, rosbag2, mcap. This is what `evmocap info --json` prints as "format".
[[nodiscard]] std::string_view to_string(FileFormat format);
/// @return a human description, e.g. "Prophesee RAW, EVT 3.0".
[[nodiscard]] std::string_view describe(FileFormat format);
/// @return whether a reader of the format can put events back in time order
/// (ReaderOptions::reorder_us): not Prophesee RAW, whose decoders keep time in order as they go.
[[nodiscard]] bool can_reorder(FileFormat format);
/// @return the format of a short name (as to_string, plus aliases like "raw", "aedat", "txt").
[[nodiscard]] std::optional<FileFormat> format_from_name(std::string_view name);
/// @return the format a file extension usually means (".raw" gives EVT 3.0), if any.
[[nodiscard]] std::optional<FileFormat> format_from_extension(const std::filesystem::path& path);

/// @brief Detects a format from the first bytes of a file (magic numbers and header lines),
/// falling back on the extension only where the content is ambiguous.
/// @param head the first bytes of the file (4 KiB or more is plenty).
/// @return nullopt when neither content nor extension identify a known format.
[[nodiscard]] std::optional<FileFormat> detect_format(std::span<const std::uint8_t> head,
                                                      const std::filesystem::path& path);

}  // namespace evmocap::io
