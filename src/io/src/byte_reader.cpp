#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <evmocap/core/error.hpp>
#include <evmocap/io/byte_reader.hpp>
#include <utility>

namespace evmocap::io {
namespace {

constexpr std::size_t kDefaultWindow = std::size_t{1} << 20;  // 1 MiB
constexpr std::size_t kMaxWindow = std::size_t{64} << 20;     // 64 MiB

}  // namespace

ByteReader ByteReader::open_file(const std::filesystem::path& path) {
  ByteReader reader;
  reader.name_ = path.string();
  reader.path_ = path;
  reader.fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (reader.fd_ < 0) {
    throw IoError(std::string("cannot open: ") + std::strerror(errno), reader.name_);
  }
  struct stat st {};
  if (::fstat(reader.fd_, &st) != 0) {
    throw IoError(std::string("cannot stat: ") + std::strerror(errno), reader.name_);
  }
  if (S_ISDIR(st.st_mode)) throw IoError("is a directory", reader.name_);
  reader.size_ = static_cast<std::uint64_t>(st.st_size);
#ifdef POSIX_FADV_SEQUENTIAL
  ::posix_fadvise(reader.fd_, 0, 0, POSIX_FADV_SEQUENTIAL);
#endif
  return reader;
}

ByteReader ByteReader::from_memory(std::span<const std::uint8_t> bytes, std::string name) {
  ByteReader reader;
  reader.name_ = std::move(name);
  reader.memory_ = bytes.data();
  reader.size_ = bytes.size();
  reader.window_ = bytes.data();
  reader.window_size_ = bytes.size();
  return reader;
}

ByteReader::ByteReader(ByteReader&& other) noexcept {
  *this = std::move(other);
}

ByteReader& ByteReader::operator=(ByteReader&& other) noexcept {
  if (this == &other) return *this;
  if (fd_ >= 0) ::close(fd_);
  name_ = std::move(other.name_);
  path_ = std::move(other.path_);
  fd_ = std::exchange(other.fd_, -1);
  size_ = other.size_;
  memory_ = other.memory_;
  const bool window_in_buffer = other.buffer_ != nullptr && other.window_ == other.buffer_.get();
  buffer_ = std::move(other.buffer_);
  buffer_capacity_ = std::exchange(other.buffer_capacity_, 0);
  window_ = window_in_buffer ? buffer_.get() : other.window_;
  window_size_ = other.window_size_;
  window_offset_ = other.window_offset_;
  position_ = other.position_;
  return *this;
}

ByteReader::~ByteReader() {
  if (fd_ >= 0) ::close(fd_);
}

void ByteReader::fail(const std::string& message, std::uint64_t at_offset) const {
  throw FormatError(message, name_, at_offset);
}

void ByteReader::refill(std::size_t wanted) {
  if (memory_ != nullptr) return;  // memory mode has everything in its window
  if (wanted > kMaxWindow) fail("record of " + std::to_string(wanted) + " bytes is too large");
  const std::size_t unread = window_size_ - position_;
  // No larger than what is left of the file (a small file costs no 1 MiB window), and not
  // zeroed: what pread does not fill is never read.
  const std::uint64_t left = size_ - std::min(size_, window_offset_ + position_);
  const std::size_t capacity = std::max(
      {std::min<std::size_t>(
           kDefaultWindow, static_cast<std::size_t>(std::min<std::uint64_t>(left, kDefaultWindow))),
       wanted, buffer_capacity_, std::size_t{1}});
  if (buffer_capacity_ < capacity) {
    auto grown = std::make_unique_for_overwrite<std::uint8_t[]>(capacity);
    if (unread > 0) std::memcpy(grown.get(), window_ + position_, unread);
    buffer_ = std::move(grown);
    buffer_capacity_ = capacity;
  } else if (unread > 0 && position_ > 0) {
    std::memmove(buffer_.get(), window_ + position_, unread);
  }
  window_offset_ += position_;
  position_ = 0;
  window_ = buffer_.get();
  window_size_ = unread;
  while (window_size_ < buffer_capacity_ && window_offset_ + window_size_ < size_) {
    const ssize_t got = ::pread(fd_, buffer_.get() + window_size_, buffer_capacity_ - window_size_,
                                static_cast<off_t>(window_offset_ + window_size_));
    if (got < 0) {
      if (errno == EINTR) continue;
      throw IoError(std::string("read failed: ") + std::strerror(errno), name_,
                    window_offset_ + window_size_);
    }
    if (got == 0) {  // the file shrank under us
      size_ = window_offset_ + window_size_;
      break;
    }
    window_size_ += static_cast<std::size_t>(got);
  }
}

std::span<const std::uint8_t> ByteReader::peek(std::size_t n) {
  if (window_size_ - position_ < n && offset() < size_) refill(n);
  const std::size_t available = std::min(n, window_size_ - position_);
  return {window_ + position_, available};
}

std::span<const std::uint8_t> ByteReader::peek_some(std::size_t limit) {
  if (position_ >= window_size_ && offset() < size_) refill(kDefaultWindow);
  return {window_ + position_, std::min(limit, window_size_ - position_)};
}

void ByteReader::consume(std::size_t n) {
  position_ += std::min(n, window_size_ - position_);
}

void ByteReader::read_exact(void* destination, std::size_t n, std::string_view what) {
  if (remaining() < n) {
    fail("truncated " + std::string(what) + ": needs " + std::to_string(n) + " bytes, " +
         std::to_string(remaining()) + " left");
  }
  auto* out = static_cast<std::uint8_t*>(destination);
  while (n > 0) {
    const std::span<const std::uint8_t> got = peek_some(n);
    if (got.empty()) fail("truncated " + std::string(what));
    std::memcpy(out, got.data(), got.size());
    consume(got.size());
    out += got.size();
    n -= got.size();
  }
}

void ByteReader::skip(std::uint64_t n, std::string_view what) {
  if (remaining() < n) {
    fail("truncated " + std::string(what) + ": needs " + std::to_string(n) + " bytes, " +
         std::to_string(remaining()) + " left");
  }
  seek(offset() + n);
}

void ByteReader::seek(std::uint64_t target) {
  target = std::min(target, size_);
  if (target >= window_offset_ && target <= window_offset_ + window_size_) {
    position_ = static_cast<std::size_t>(target - window_offset_);
    return;
  }
  window_offset_ = target;
  window_size_ = 0;
  position_ = 0;
}

std::string ByteReader::read_line(std::size_t max_length, std::string_view what) {
  const std::uint64_t start = offset();
  const std::span<const std::uint8_t> window = peek(max_length);
  const auto newline = std::find(window.begin(), window.end(), std::uint8_t{'\n'});
  if (newline == window.end()) {
    fail("unterminated " + std::string(what) + " (no newline within " + std::to_string(max_length) +
             " bytes)",
         start);
  }
  std::size_t length = static_cast<std::size_t>(newline - window.begin());
  std::string line(reinterpret_cast<const char*>(window.data()), length);
  consume(length + 1);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

}  // namespace evmocap::io
