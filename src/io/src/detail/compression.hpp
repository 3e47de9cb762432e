#pragma once

// Internal: whole-frame decompression (LZ4 frame, ZSTD frame, bzip2 stream) and LZ4 frame
// compression, with a bound on the decompressed size so that a corrupt or hostile length can
// neither exhaust memory nor hang.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace evmocap::io::detail {

/// Raised by the functions below; the caller adds file and offset.
struct DecompressionFailure {
  std::string what;
};

/// Decompresses one LZ4 frame (or several concatenated) into `out` (replaced).
/// @param expected_size the decompressed size if the container states it, else 0.
void decompress_lz4_frame(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out,
                          std::size_t expected_size, std::size_t max_size);
/// Decompresses ZSTD frame(s) into `out` (replaced).
void decompress_zstd(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out,
                     std::size_t expected_size, std::size_t max_size);
/// Decompresses a bzip2 stream into `out` (replaced).
void decompress_bzip2(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out,
                      std::size_t expected_size, std::size_t max_size);

/// Compresses `in` into one LZ4 frame (appended to `out`).
void compress_lz4_frame(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out,
                        bool high_compression);

}  // namespace evmocap::io::detail
