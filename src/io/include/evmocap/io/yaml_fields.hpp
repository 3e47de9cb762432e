#pragma once

/// @file
/// @brief Strict reading of YAML mappings: every key is checked for type and range, unknown keys
/// are refused, and errors name the full key path (`bodies[1].leds[0].frequency_hz`) and line.

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace evmocap::io {

/// @brief One YAML mapping being read. Call finish() once every known key has been read.
class YamlFields {
 public:
  /// @throws ConfigError when `node` is not a mapping.
  YamlFields(YAML::Node node, std::string path, std::string file);

  [[nodiscard]] bool has(const std::string& key) const;
  /// @return the full path of a key of this mapping, for messages.
  [[nodiscard]] std::string path_of(const std::string& key) const;
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] const std::string& file() const { return file_; }

  /// @throws ConfigError naming the key when it is missing or not a finite number in
  /// [minimum, maximum].
  [[nodiscard]] double number(const std::string& key, double minimum, double maximum);
  /// @return the number, or `fallback` when the key is absent.
  [[nodiscard]] double number_or(const std::string& key, double fallback, double minimum,
                                 double maximum);
  [[nodiscard]] long long integer(const std::string& key, long long minimum, long long maximum);
  [[nodiscard]] long long integer_or(const std::string& key, long long fallback, long long minimum,
                                     long long maximum);
  [[nodiscard]] bool boolean_or(const std::string& key, bool fallback);
  [[nodiscard]] std::string text(const std::string& key);
  [[nodiscard]] std::string text_or(const std::string& key, const std::string& fallback);
  /// @return the value, which must be one of `choices`.
  [[nodiscard]] std::string choice_or(const std::string& key, const std::string& fallback,
                                      const std::vector<std::string>& choices);
  /// @return a list of numbers; `size` 0 accepts any length >= 1.
  [[nodiscard]] std::vector<double> numbers(const std::string& key, std::size_t size = 0);
  [[nodiscard]] Eigen::Vector3d vector3(const std::string& key);
  [[nodiscard]] Eigen::Vector3d vector3_or(const std::string& key, const Eigen::Vector3d& fallback);
  /// @return a list of at least `min_count` points [x, y, z], each coordinate finite and within
  /// +-`max_abs`.
  [[nodiscard]] std::vector<Eigen::Vector3d> points(
      const std::string& key, std::size_t min_count,
      double max_abs = std::numeric_limits<double>::infinity());
  /// @return the nested mapping.
  [[nodiscard]] YamlFields map(const std::string& key);
  /// @return each element of a list of mappings.
  [[nodiscard]] std::vector<YamlFields> maps(const std::string& key);
  /// @return the raw node (marked as read), or an undefined node when absent.
  [[nodiscard]] YAML::Node node(const std::string& key);

  /// @throws ConfigError naming the first key that was never read (an unknown key).
  void finish() const;

  /// @brief A ConfigError about `key` of this mapping, with the line it is on.
  [[nodiscard]] class ConfigError error(const std::string& key, const std::string& detail) const;

 private:
  [[nodiscard]] YAML::Node required(const std::string& key);

  YAML::Node node_;
  std::string path_;
  std::string file_;
  std::set<std::string> read_;
};

/// @brief Parses YAML text; `file` names it in errors. @throws FormatError with the line.
[[nodiscard]] YAML::Node parse_yaml(const std::string& text, const std::string& file);

}  // namespace evmocap::io
