#pragma once

/// @file
/// @brief Whole-file text reading, and buffered text writing to a temporary file that replaces
/// the target only on close(), so that no reader ever sees half a file.

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace evmocap::io {

namespace detail {
class ByteWriter;
}

/// @return the file's bytes. @throws IoError when it cannot be read.
[[nodiscard]] std::string read_text_file(const std::filesystem::path& path);

/// @brief Writes `text` to `path` through a temporary file. @throws IoError.
void write_text_file(const std::filesystem::path& path, std::string_view text);

/// @brief A text file written in pieces; moved into place by close(), removed if destroyed
/// without it.
class TextFileWriter {
 public:
  /// @throws IoError when the file cannot be created.
  explicit TextFileWriter(const std::filesystem::path& path);
  ~TextFileWriter();
  TextFileWriter(const TextFileWriter&) = delete;
  TextFileWriter& operator=(const TextFileWriter&) = delete;
  TextFileWriter(TextFileWriter&&) noexcept;
  TextFileWriter& operator=(TextFileWriter&&) noexcept;

  void write(std::string_view text);
  /// @brief Appends printf-style formatted text (at most 1 KiB per call).
  void printf(const char* format, ...) __attribute__((format(printf, 2, 3)));
  /// @brief Appends `value` with `decimals` digits after the point, the text printf's "%.*f"
  /// gives, several times faster (std::to_chars): for files of many numbers.
  void write_fixed(double value, int decimals);
  /// @brief Appends `value` in decimal.
  void write_integer(long long value);
  /// @throws IoError.
  void close();

 private:
  std::unique_ptr<detail::ByteWriter> out_;
};

}  // namespace evmocap::io
