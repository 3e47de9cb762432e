#pragma once

// Internal: decompression of LZ4 frames, ZSTD frames and bzip2 streams into a reusable buffer,
// with a bound on the decompressed size so that a corrupt or hostile length can neither exhaust
// memory nor hang; and LZ4 frame compression for the writers.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace evmocap::io::detail {

/// Raised by the functions below; the caller adds file and offset.
struct DecompressionFailure {
  std::string what;
};

/// Decompresses whole frames into a buffer that is kept between calls: no allocation and no
/// zeroing once it has grown to the largest packet.
class Decompressor {
 public:
  enum class Codec { kLz4Frame, kZstd, kBzip2 };

  explicit Decompressor(Codec codec);
  ~Decompressor();
  Decompressor(const Decompressor&) = delete;
  Decompressor& operator=(const Decompressor&) = delete;

  /// Decompresses `in` (one or more concatenated frames).
  /// @param expected_size the size the container states, or 0.
  /// @return the decompressed bytes, valid until the next call.
  /// @throws DecompressionFailure on corrupt or truncated input, or output beyond max_size.
  std::span<const std::uint8_t> decompress(std::span<const std::uint8_t> in,
                                           std::size_t expected_size, std::size_t max_size);

  /// Grows the output buffer to `size` bytes now (capped at max_size), so that a later
  /// decompress() of up to that size allocates nothing; used to allocate on the reader's
  /// thread rather than a helper's.
  void prepare(std::size_t size, std::size_t max_size) {
    reserve(std::min(size, max_size), max_size);
  }

 private:
  void reserve(std::size_t size, std::size_t max_size);
  std::size_t lz4(std::span<const std::uint8_t> in, std::size_t max_size);
  std::size_t zstd(std::span<const std::uint8_t> in, std::size_t max_size);
  std::size_t bzip2(std::span<const std::uint8_t> in, std::size_t max_size);

  /// Bytes that are not zeroed when they grow (a vector's resize would write each one twice).
  class Buffer {
   public:
    [[nodiscard]] std::uint8_t* data() { return bytes_.get(); }
    [[nodiscard]] std::size_t size() const { return size_; }
    void resize(std::size_t size);  // grows only, keeping the content

   private:
    std::unique_ptr<std::uint8_t[]> bytes_;
    std::size_t size_{0};
  };

  Codec codec_;
  struct Contexts;
  std::unique_ptr<Contexts> contexts_;
  Buffer buffer_;
};

/// The codec a container names a compression by ("lz4", "bz2", "zstd"), if known.
[[nodiscard]] std::optional<Decompressor::Codec> codec_from_name(std::string_view name);

/// One decompressor per codec, created on first use: a container's chunks may use several.
class DecompressorSet {
 public:
  /// @throws DecompressionFailure as Decompressor::decompress.
  std::span<const std::uint8_t> decompress(Decompressor::Codec codec,
                                           std::span<const std::uint8_t> in,
                                           std::size_t expected_size, std::size_t max_size);

 private:
  std::array<std::optional<Decompressor>, 3> by_codec_{};
};

/// Compresses `in` into one LZ4 frame (appended to `out`), with independent 64 KiB blocks and the
/// content size in the frame header.
void compress_lz4_frame(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out,
                        bool high_compression);

}  // namespace evmocap::io::detail
