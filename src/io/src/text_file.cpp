#include <charconv>
#include <cstdarg>
#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/io/text_file.hpp>
#include <fstream>
#include <sstream>
#include <system_error>

#include "detail/byte_writer.hpp"

namespace evmocap::io {

std::string read_text_file(const std::filesystem::path& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) throw IoError("is a directory", path.string());
  if (std::filesystem::exists(path, error) && !std::filesystem::is_regular_file(path, error))
    throw IoError("not a regular file", path.string());
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open", path.string());
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw IoError("cannot read", path.string());
  return text.str();
}

void write_text_file(const std::filesystem::path& path, std::string_view text) {
  TextFileWriter writer(path);
  writer.write(text);
  writer.close();
}

TextFileWriter::TextFileWriter(const std::filesystem::path& path)
    : out_(std::make_unique<detail::ByteWriter>(path)) {}
TextFileWriter::~TextFileWriter() = default;
TextFileWriter::TextFileWriter(TextFileWriter&&) noexcept = default;
TextFileWriter& TextFileWriter::operator=(TextFileWriter&&) noexcept = default;

void TextFileWriter::write(std::string_view text) {
  out_->write(text);
}

void TextFileWriter::printf(const char* format, ...) {
  constexpr std::size_t kMaxLine = 1024;
  std::uint8_t* space = out_->reserve(kMaxLine);
  va_list arguments;
  va_start(arguments, format);
  const int written = std::vsnprintf(reinterpret_cast<char*>(space), kMaxLine, format, arguments);
  va_end(arguments);
  const std::size_t used =
      written < 0 ? 0 : std::min(static_cast<std::size_t>(written), kMaxLine - 1);
  out_->unreserve(kMaxLine - used);
}

void TextFileWriter::write_fixed(double value, int decimals) {
  // Enough for any value below 1e40 at up to 20 decimals; larger ones take printf's path.
  constexpr std::size_t kMaxChars = 64;
  char* const space = reinterpret_cast<char*>(out_->reserve(kMaxChars));
  const std::to_chars_result result =
      std::to_chars(space, space + kMaxChars, value, std::chars_format::fixed, decimals);
  if (result.ec == std::errc{}) {
    out_->unreserve(kMaxChars - static_cast<std::size_t>(result.ptr - space));
    return;
  }
  out_->unreserve(kMaxChars);
  printf("%.*f", decimals, value);
}

void TextFileWriter::write_integer(long long value) {
  constexpr std::size_t kMaxChars = 24;
  char* const space = reinterpret_cast<char*>(out_->reserve(kMaxChars));
  const std::to_chars_result result = std::to_chars(space, space + kMaxChars, value);
  out_->unreserve(kMaxChars - static_cast<std::size_t>(result.ptr - space));
}

void TextFileWriter::close() {
  out_->commit();
}

}  // namespace evmocap::io
