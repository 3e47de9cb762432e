#pragma once

/// @file
/// @brief Scenario files (YAML). Every key is checked: unknown keys, missing fields and
/// impossible values end in a ConfigError naming the key path and line. docs/simulator.md
/// documents every key.

#include <evmocap/io/yaml_fields.hpp>
#include <evmocap/sim/scenario.hpp>
#include <filesystem>
#include <string>

namespace evmocap::sim {

/// @brief Reads a scenario file; TUM files it names are read relative to its folder.
/// @throws IoError, FormatError (invalid YAML) or ConfigError (a key).
[[nodiscard]] Scenario load_scenario(const std::filesystem::path& path);
/// @brief Parses scenario text. `file` names it in errors; `folder` resolves relative paths.
[[nodiscard]] Scenario parse_scenario(const std::string& text, const std::string& file,
                                      const std::filesystem::path& folder);

/// @brief Reads a scenario's `sensor` block (missions take the same block as their `camera`);
/// `output_format` gets the format its preset writes.
[[nodiscard]] SensorConfig read_sensor(io::YamlFields sensor, std::uint64_t seed,
                                       const std::filesystem::path& folder,
                                       std::string& output_format);
/// @brief Reads one LED of a body's `leds` list.
[[nodiscard]] LedConfig read_led(io::YamlFields led);
/// @brief Reads a body's `frame` block over the values in `frame`.
void read_frame(io::YamlFields fields, FrameConfig& frame);

/// @brief The camera pose looking from `position_m` at `target_m` (camera z forward, y down);
/// `up` is the world direction that should appear up in the image.
[[nodiscard]] RigidTransform look_at(const Eigen::Vector3d& position_m,
                                     const Eigen::Vector3d& target_m, const Eigen::Vector3d& up);

}  // namespace evmocap::sim
