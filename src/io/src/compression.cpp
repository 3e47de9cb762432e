#include "detail/compression.hpp"

#include <bzlib.h>
#include <lz4frame.h>
#include <lz4hc.h>
#include <zstd.h>

#include <algorithm>
#include <cstring>

namespace evmocap::io::detail {

struct Decompressor::Contexts {
  LZ4F_dctx* lz4{nullptr};
  ZSTD_DStream* zstd{nullptr};
  ~Contexts() {
    if (lz4 != nullptr) LZ4F_freeDecompressionContext(lz4);
    if (zstd != nullptr) ZSTD_freeDStream(zstd);
  }
};

Decompressor::Decompressor(Codec codec) : codec_(codec), contexts_(std::make_unique<Contexts>()) {
  if (codec == Codec::kLz4Frame &&
      LZ4F_isError(LZ4F_createDecompressionContext(&contexts_->lz4, LZ4F_VERSION))) {
    throw DecompressionFailure{"cannot create an LZ4 context"};
  }
  if (codec == Codec::kZstd && (contexts_->zstd = ZSTD_createDStream()) == nullptr) {
    throw DecompressionFailure{"cannot create a ZSTD context"};
  }
}

Decompressor::~Decompressor() = default;

void Decompressor::Buffer::resize(std::size_t size) {
  if (size <= size_) return;
  std::unique_ptr<std::uint8_t[]> grown(new std::uint8_t[size]);  // default-initialised
  if (size_ > 0) std::memcpy(grown.get(), bytes_.get(), size_);
  bytes_ = std::move(grown);
  size_ = size;
}

void Decompressor::reserve(std::size_t size, std::size_t max_size) {
  if (size > max_size) {
    throw DecompressionFailure{"decompressed data exceeds " + std::to_string(max_size) + " bytes"};
  }
  buffer_.resize(size);
}

std::span<const std::uint8_t> Decompressor::decompress(std::span<const std::uint8_t> in,
                                                       std::size_t expected_size,
                                                       std::size_t max_size) {
  reserve(expected_size > 0 ? expected_size
                            : std::min(std::max<std::size_t>(in.size() * 4, 4096), max_size),
          max_size);
  std::size_t size = 0;
  switch (codec_) {
    case Codec::kLz4Frame:
      size = lz4(in, max_size);
      break;
    case Codec::kZstd:
      size = zstd(in, max_size);
      break;
    case Codec::kBzip2:
      size = bzip2(in, max_size);
      break;
  }
  return {buffer_.data(), size};
}

std::size_t Decompressor::lz4(std::span<const std::uint8_t> in, std::size_t max_size) {
  LZ4F_resetDecompressionContext(contexts_->lz4);
  std::size_t in_pos = 0, out_pos = 0;
  std::size_t hint = 1;  // 0 once a frame is complete
  while (in_pos < in.size() || hint != 0) {
    if (out_pos == buffer_.size())
      reserve(std::max<std::size_t>(buffer_.size() * 2, 4096), max_size);
    std::size_t out_room = buffer_.size() - out_pos;
    std::size_t in_room = in.size() - in_pos;
    hint = LZ4F_decompress(contexts_->lz4, buffer_.data() + out_pos, &out_room,
                           in_room > 0 ? in.data() + in_pos : nullptr, &in_room, nullptr);
    if (LZ4F_isError(hint)) {
      throw DecompressionFailure{std::string("corrupt LZ4 frame: ") + LZ4F_getErrorName(hint)};
    }
    in_pos += in_room;
    out_pos += out_room;
    if (in_room == 0 && out_room == 0 && out_pos < buffer_.size()) {
      throw DecompressionFailure{"truncated LZ4 frame"};  // room to write, nothing to read
    }
  }
  return out_pos;
}

std::size_t Decompressor::zstd(std::span<const std::uint8_t> in, std::size_t max_size) {
  ZSTD_initDStream(contexts_->zstd);
  ZSTD_inBuffer input{in.data(), in.size(), 0};
  std::size_t out_pos = 0;
  std::size_t pending = 1;  // 0 once a frame is complete and flushed
  while (input.pos < input.size || pending != 0) {
    if (out_pos == buffer_.size())
      reserve(std::max<std::size_t>(buffer_.size() * 2, 4096), max_size);
    ZSTD_outBuffer output{buffer_.data() + out_pos, buffer_.size() - out_pos, 0};
    const std::size_t in_before = input.pos;
    pending = ZSTD_decompressStream(contexts_->zstd, &output, &input);
    if (ZSTD_isError(pending)) {
      throw DecompressionFailure{std::string("corrupt ZSTD frame: ") + ZSTD_getErrorName(pending)};
    }
    out_pos += output.pos;
    if (input.pos == in_before && output.pos == 0 && out_pos < buffer_.size()) {
      throw DecompressionFailure{"truncated ZSTD frame"};  // room to write, nothing to read
    }
  }
  return out_pos;
}

std::size_t Decompressor::bzip2(std::span<const std::uint8_t> in, std::size_t max_size) {
  bz_stream stream{};
  if (BZ2_bzDecompressInit(&stream, 0, 0) != BZ_OK) {
    throw DecompressionFailure{"cannot create a bzip2 context"};
  }
  const std::unique_ptr<bz_stream, decltype(&BZ2_bzDecompressEnd)> guard(&stream,
                                                                         &BZ2_bzDecompressEnd);
  // bzlib takes non-const pointers but does not write the input.
  stream.next_in = const_cast<char*>(reinterpret_cast<const char*>(in.data()));
  stream.avail_in = static_cast<unsigned>(std::min<std::size_t>(in.size(), 0xFFFFFFFFu));
  std::size_t out_pos = 0;
  while (true) {
    if (out_pos == buffer_.size())
      reserve(std::max<std::size_t>(buffer_.size() * 2, 4096), max_size);
    stream.next_out = reinterpret_cast<char*>(buffer_.data() + out_pos);
    stream.avail_out =
        static_cast<unsigned>(std::min<std::size_t>(buffer_.size() - out_pos, 0xFFFFFFFFu));
    const unsigned before_in = stream.avail_in;
    const unsigned before_out = stream.avail_out;
    const int status = BZ2_bzDecompress(&stream);
    out_pos += before_out - stream.avail_out;
    if (status == BZ_STREAM_END) break;
    if (status != BZ_OK)
      throw DecompressionFailure{"corrupt bzip2 stream (" + std::to_string(status) + ")"};
    if (stream.avail_in == 0 && before_in == 0 && stream.avail_out == before_out) {
      throw DecompressionFailure{"truncated bzip2 stream"};
    }
  }
  return out_pos;
}

std::optional<Decompressor::Codec> codec_from_name(std::string_view name) {
  if (name == "lz4") return Decompressor::Codec::kLz4Frame;
  if (name == "bz2") return Decompressor::Codec::kBzip2;
  if (name == "zstd") return Decompressor::Codec::kZstd;
  return std::nullopt;
}

std::span<const std::uint8_t> DecompressorSet::decompress(Decompressor::Codec codec,
                                                          std::span<const std::uint8_t> in,
                                                          std::size_t expected_size,
                                                          std::size_t max_size) {
  std::optional<Decompressor>& decompressor = by_codec_[static_cast<std::size_t>(codec)];
  if (!decompressor) decompressor.emplace(codec);
  return decompressor->decompress(in, expected_size, max_size);
}

void compress_lz4_frame(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out,
                        bool high_compression) {
  LZ4F_preferences_t preferences{};
  preferences.frameInfo.contentSize = in.size();
  preferences.frameInfo.blockMode = LZ4F_blockIndependent;
  preferences.frameInfo.blockSizeID = LZ4F_max64KB;
  preferences.compressionLevel = high_compression ? LZ4HC_CLEVEL_DEFAULT : 0;
  const std::size_t bound = LZ4F_compressFrameBound(in.size(), &preferences);
  const std::size_t start = out.size();
  out.resize(start + bound);
  const std::size_t written =
      LZ4F_compressFrame(out.data() + start, bound, in.data(), in.size(), &preferences);
  if (LZ4F_isError(written)) {
    throw DecompressionFailure{std::string("LZ4 compression failed: ") +
                               LZ4F_getErrorName(written)};
  }
  out.resize(start + written);
}

}  // namespace evmocap::io::detail
