#include <evmocap/core/error.hpp>
#include <string>
#include <utility>

namespace evmocap {
namespace {

std::string compose(const std::string& message, const std::string& file,
                    std::optional<std::uint64_t> byte_offset) {
  std::string text;
  if (!file.empty()) text = file + ": ";
  text += message;
  if (byte_offset) text += " at byte " + std::to_string(*byte_offset);
  return text;
}

}  // namespace

Error::Error(std::string message, std::string file, std::optional<std::uint64_t> byte_offset,
             SourceLocation where)
    : std::runtime_error(compose(message, file, byte_offset)),
      message_(std::move(message)),
      file_(std::move(file)),
      byte_offset_(byte_offset),
      where_(where) {}

ConfigError::ConfigError(std::string key, const std::string& message, std::string file,
                         SourceLocation where)
    : Error("'" + key + "': " + message, std::move(file), std::nullopt, where),
      key_(std::move(key)),
      detail_(message) {}

}  // namespace evmocap
