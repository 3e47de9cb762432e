#pragma once

/// @file
/// @brief Sequential, buffered reading of a file or a memory block, with byte offsets for error
/// messages. Constant memory: the buffer holds a window of the file, never the whole file.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace evmocap::io {

/// @brief Reads bytes in order from a file (through a bounded buffer) or from memory (zero copy).
class ByteReader {
 public:
  /// @brief Opens a file for reading.
  /// @throws IoError when the file cannot be opened or is a directory.
  static ByteReader open_file(const std::filesystem::path& path);
  /// @brief Reads from memory that must outlive the reader.
  /// @param name used in error messages in place of a file name.
  static ByteReader from_memory(std::span<const std::uint8_t> bytes, std::string name);

  ByteReader(ByteReader&& other) noexcept;
  ByteReader& operator=(ByteReader&& other) noexcept;
  ByteReader(const ByteReader&) = delete;
  ByteReader& operator=(const ByteReader&) = delete;
  ~ByteReader();

  /// @return the file name (or memory name) used in error messages.
  [[nodiscard]] const std::string& name() const { return name_; }
  /// @return the path of the file, or empty for memory.
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  /// @return total size in bytes.
  [[nodiscard]] std::uint64_t size() const { return size_; }
  /// @return offset of the next unread byte.
  [[nodiscard]] std::uint64_t offset() const { return window_offset_ + position_; }
  /// @return bytes left to read.
  [[nodiscard]] std::uint64_t remaining() const { return size_ - offset(); }
  [[nodiscard]] bool at_end() const { return offset() >= size_; }

  /// @brief Makes up to `n` bytes available without consuming them. Returns fewer only at the end
  /// of the data. Invalidated by the next call that moves or refills.
  /// @throws FormatError if `n` exceeds the largest window (64 MiB).
  [[nodiscard]] std::span<const std::uint8_t> peek(std::size_t n);
  /// @brief Like peek(), but returns whatever is buffered (refilling when empty), up to `limit`.
  [[nodiscard]] std::span<const std::uint8_t> peek_some(std::size_t limit = SIZE_MAX);
  /// @brief All the data, for a reader that must hand the whole of it to a library (memory
  /// mode only; empty for files).
  [[nodiscard]] std::span<const std::uint8_t> peek_all() const {
    return memory_ != nullptr ? std::span<const std::uint8_t>(memory_, size_)
                              : std::span<const std::uint8_t>();
  }
  /// @brief Advances past `n` bytes already returned by peek().
  void consume(std::size_t n);

  /// @brief Reads exactly `n` bytes into `destination`.
  /// @throws FormatError "truncated <what>" at the current offset when fewer remain.
  void read_exact(void* destination, std::size_t n, std::string_view what);
  /// @brief Skips `n` bytes. @throws FormatError when fewer remain.
  void skip(std::uint64_t n, std::string_view what);
  /// @brief Moves to an absolute offset (<= size()).
  void seek(std::uint64_t offset);
  /// @brief Reads a line ending in '\n' (which is not returned; a trailing '\r' is dropped).
  /// @throws FormatError when no '\n' appears within `max_length` bytes.
  [[nodiscard]] std::string read_line(std::size_t max_length, std::string_view what);

  /// @brief Throws FormatError naming this file and the byte offset.
  [[noreturn]] void fail(const std::string& message, std::uint64_t at_offset) const;
  /// @brief Throws FormatError at the current offset.
  [[noreturn]] void fail(const std::string& message) const { fail(message, offset()); }

  template <typename T>
  [[nodiscard]] T read_le(std::string_view what) {
    std::uint8_t bytes[sizeof(T)];
    read_exact(bytes, sizeof(T), what);
    T value{};
    for (std::size_t i = sizeof(T); i-- > 0;) {
      value = static_cast<T>(static_cast<std::uint64_t>(value) << 8 | bytes[i]);
    }
    return value;
  }

 private:
  ByteReader() = default;
  void refill(std::size_t wanted);

  std::string name_;
  std::filesystem::path path_;
  int fd_{-1};
  std::uint64_t size_{0};
  const std::uint8_t* memory_{nullptr};     // memory mode: the whole data
  std::unique_ptr<std::uint8_t[]> buffer_;  // file mode: the window (not zeroed)
  std::size_t buffer_capacity_{0};
  const std::uint8_t* window_{nullptr};  // start of the current window
  std::size_t window_size_{0};
  std::uint64_t window_offset_{0};  // file offset of window_[0]
  std::size_t position_{0};         // read position inside the window
};

}  // namespace evmocap::io
