#pragma once

/// @file
/// @brief The marker model file (YAML): `bodies`, each with a `name` and its `markers` (LEDs: id,
/// frequency_hz, position_m in the body frame); `leds` is accepted for `markers`. Other keys
/// are ignored on reading, so that files may carry more.

#include <evmocap/core/marker_model.hpp>
#include <filesystem>
#include <string>

namespace evmocap::io {

/// @throws IoError when unreadable; FormatError on invalid YAML; ConfigError naming the key
/// that is missing or wrong (duplicate body names or LED ids, frequency <= 0).
[[nodiscard]] MarkerModel read_marker_yaml(const std::filesystem::path& path);
[[nodiscard]] MarkerModel parse_marker_yaml(const std::string& text, const std::string& file);

/// @return the model as marker YAML.
[[nodiscard]] std::string to_marker_yaml(const MarkerModel& model);
/// @brief Writes to_marker_yaml() to a file. @throws IoError.
void write_marker_yaml(const MarkerModel& model, const std::filesystem::path& path);

}  // namespace evmocap::io
