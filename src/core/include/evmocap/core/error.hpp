#pragma once

/// @file
/// @brief The evmocap exception hierarchy. Setup, configuration and IO errors are thrown as one
/// of these; hot paths return values instead.

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

namespace evmocap {

/// @brief Where an error was raised. std::source_location is unavailable with clang 14 on
/// libstdc++ 12; these builtins work on both compilers.
struct SourceLocation {
  const char* file{""};
  unsigned line{0};
  const char* function{""};

  /// @return the location of the caller (when used as a default argument).
  static constexpr SourceLocation current(const char* file = __builtin_FILE(),
                                          unsigned line = __builtin_LINE(),
                                          const char* function = __builtin_FUNCTION()) {
    return SourceLocation{file, line, function};
  }
};

/// @brief Base of every evmocap exception. Carries where it was raised, and optionally the file
/// and byte offset it concerns. `what()` reads `<file>: <message> at byte <n>`.
class Error : public std::runtime_error {
 public:
  /// @param message what went wrong, without the file name.
  /// @param file the file concerned, or empty.
  /// @param byte_offset the byte offset in `file` where the problem was found, if known.
  explicit Error(std::string message, std::string file = {},
                 std::optional<std::uint64_t> byte_offset = std::nullopt,
                 SourceLocation where = SourceLocation::current());

  /// @return the message without file name and offset.
  [[nodiscard]] const std::string& message() const noexcept { return message_; }
  /// @return the file concerned, or empty.
  [[nodiscard]] const std::string& file() const noexcept { return file_; }
  /// @return the byte offset in file(), if known.
  [[nodiscard]] std::optional<std::uint64_t> byte_offset() const noexcept { return byte_offset_; }
  /// @return the source location that raised the error.
  [[nodiscard]] const SourceLocation& where() const noexcept { return where_; }

 private:
  std::string message_;
  std::string file_;
  std::optional<std::uint64_t> byte_offset_;
  SourceLocation where_;
};

/// @brief An invalid configuration value or argument. `key()` names the offending setting.
class ConfigError : public Error {
 public:
  /// @param key the configuration key or parameter name at fault.
  /// @param message what is wrong with it.
  /// @param file the configuration file, if the value came from one.
  ConfigError(std::string key, const std::string& message, std::string file = {},
              SourceLocation where = SourceLocation::current());
  /// @return the configuration key at fault.
  [[nodiscard]] const std::string& key() const noexcept { return key_; }
  /// @return what is wrong with the key, without the key itself.
  [[nodiscard]] const std::string& detail() const noexcept { return detail_; }

 private:
  std::string key_;
  std::string detail_;
};

/// @brief A file could not be opened, read or written.
class IoError : public Error {
 public:
  using Error::Error;
};

/// @brief A file's content does not follow its format (truncated, corrupt, unsupported).
class FormatError : public Error {
 public:
  using Error::Error;
};

}  // namespace evmocap
