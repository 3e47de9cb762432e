#pragma once

#include <cstdint>
/// @file
/// @brief TUM trajectory files: one pose per line, `t tx ty tz qx qy qz qw` (seconds, metres,
/// unit quaternion), `#` comments.

#include <cstdint>
#include <evmocap/core/trajectory.hpp>
#include <evmocap/io/text_file.hpp>
#include <filesystem>
#include <string>

namespace evmocap::io {

/// @brief Reads a TUM file. Quaternions are normalised.
/// @throws IoError when unreadable; FormatError naming the line and byte of a malformed line,
/// a quaternion far from unit length, or a time not later than the line before.
[[nodiscard]] Trajectory read_tum(const std::filesystem::path& path);
[[nodiscard]] Trajectory parse_tum(const std::string& text, const std::string& file);

/// @brief Writes TUM lines as poses arrive (9 decimals everywhere).
class TumWriter {
 public:
  /// @param comment written as a `#` line first, when not empty.
  /// @throws IoError when the file cannot be created.
  explicit TumWriter(const std::filesystem::path& path, const std::string& comment = {});

  void write(const StampedPose& pose);
  /// A pose at a whole microsecond, its time written exactly (the seconds of an epoch time,
  /// 1.7e9, would lose a fraction of a microsecond in a double).
  void write(std::int64_t t_us, const RigidTransform& pose);
  /// @throws IoError.
  void close() { out_.close(); }
  [[nodiscard]] std::size_t poses_written() const { return poses_written_; }

 private:
  void write_pose(const RigidTransform& pose);  // after the time: position, quaternion, newline

  TextFileWriter out_;
  std::size_t poses_written_{0};
};

/// @brief Writes a whole trajectory. @throws IoError.
void write_tum(const Trajectory& trajectory, const std::filesystem::path& path,
               const std::string& comment = {});

}  // namespace evmocap::io
