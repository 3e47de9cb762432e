#pragma once

// Internal: buffered writing to a temporary file that replaces the target only on commit().

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace evmocap::io::detail {

class ByteWriter {
 public:
  /// @throws IoError when the temporary file cannot be created.
  explicit ByteWriter(const std::filesystem::path& target);
  ~ByteWriter();
  ByteWriter(const ByteWriter&) = delete;
  ByteWriter& operator=(const ByteWriter&) = delete;

  void write(const void* data, std::size_t size);
  void write(std::span<const std::uint8_t> bytes) { write(bytes.data(), bytes.size()); }
  void write(std::string_view text) { write(text.data(), text.size()); }
  /// @brief Direct access to `size` bytes of buffer space, to be filled before the next call.
  [[nodiscard]] std::uint8_t* reserve(std::size_t size);
  /// @brief Gives back the last `size` bytes of a reserve() that were not used.
  void unreserve(std::size_t size) { buffer_.resize(buffer_.size() - size); }
  /// @return bytes written so far (the offset of the next byte).
  [[nodiscard]] std::uint64_t offset() const { return flushed_ + buffer_.size(); }
  /// @brief Flushes, closes and renames the temporary file onto the target. @throws IoError.
  void commit();
  [[nodiscard]] const std::string& name() const { return name_; }

 private:
  void flush();
  void write_all(const std::uint8_t* data, std::size_t size);

  std::filesystem::path target_;
  std::filesystem::path temporary_;
  std::string name_;
  int fd_{-1};
  std::vector<std::uint8_t> buffer_;
  std::uint64_t flushed_{0};
};

}  // namespace evmocap::io::detail
