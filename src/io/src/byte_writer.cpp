#include "detail/byte_writer.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <evmocap/core/error.hpp>

namespace evmocap::io::detail {
namespace {

constexpr std::size_t kBufferBytes = std::size_t{1} << 20;

}  // namespace

ByteWriter::ByteWriter(const std::filesystem::path& target)
    : target_(target), name_(target.string()) {
  if (std::filesystem::is_directory(target)) throw IoError("is a directory", name_);
  temporary_ = target;
  temporary_ += ".partial-" + std::to_string(::getpid());
  fd_ = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw IoError(std::string("cannot create: ") + std::strerror(errno), name_);
  buffer_.reserve(kBufferBytes);
}

ByteWriter::~ByteWriter() {
  if (fd_ >= 0) {
    ::close(fd_);
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }
}

void ByteWriter::write(const void* data, std::size_t size) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  if (buffer_.size() + size > kBufferBytes) flush();
  if (size >= kBufferBytes) {
    write_all(p, size);  // large blocks bypass the buffer
    return;
  }
  buffer_.insert(buffer_.end(), p, p + size);
}

std::uint8_t* ByteWriter::reserve(std::size_t size) {
  if (buffer_.size() + size > kBufferBytes) flush();
  const std::size_t at = buffer_.size();
  buffer_.resize(at + size);
  return buffer_.data() + at;
}

void ByteWriter::write_all(const std::uint8_t* data, std::size_t size) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd_, data + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw IoError(std::string("write failed: ") + std::strerror(errno), name_, flushed_ + done);
    }
    done += static_cast<std::size_t>(n);
  }
  flushed_ += size;
}

void ByteWriter::flush() {
  write_all(buffer_.data(), buffer_.size());
  buffer_.clear();
}

void ByteWriter::commit() {
  flush();
  if (::close(fd_) != 0) {
    fd_ = -1;
    throw IoError(std::string("close failed: ") + std::strerror(errno), name_);
  }
  fd_ = -1;
  std::error_code error;
  std::filesystem::rename(temporary_, target_, error);
  if (error) {
    std::filesystem::remove(temporary_, error);
    throw IoError("cannot move the written file into place: " + error.message(), name_);
  }
}

}  // namespace evmocap::io::detail
