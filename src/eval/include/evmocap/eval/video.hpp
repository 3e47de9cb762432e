#pragma once

/// @file
/// @brief An MP4 video of pictures, through Debian's FFmpeg libraries: H.264 (libx264) when the
/// build of libavcodec has it, MPEG-4 part 2 otherwise.

#include <evmocap/eval/event_image.hpp>
#include <filesystem>
#include <memory>
#include <string>

namespace evmocap::eval {

/// @brief Writes pictures of one size as the frames of an MP4 file.
class Mp4Writer {
 public:
  /// @param width_px, height_px the pictures' size (odd sizes are padded by one pixel).
  /// @throws IoError when the file or the encoder cannot be opened.
  Mp4Writer(const std::filesystem::path& path, int width_px, int height_px, double frames_per_s);
  ~Mp4Writer();
  Mp4Writer(const Mp4Writer&) = delete;
  Mp4Writer& operator=(const Mp4Writer&) = delete;

  /// @throws ConfigError when the picture's size differs; IoError when encoding fails.
  void write(const RgbImage& picture);
  /// @brief Flushes the encoder and finishes the file. @throws IoError.
  void close();
  /// @return the encoder used ("libx264" or "mpeg4").
  [[nodiscard]] const std::string& codec() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace evmocap::eval
