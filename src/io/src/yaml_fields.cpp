#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/yaml_fields.hpp>
#include <sstream>

namespace evmocap::io {
namespace {

std::string line_of(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  if (mark.line < 0) return {};
  return " (line " + std::to_string(mark.line + 1) + ")";
}

std::string describe(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a mapping";
  return "nothing";
}

}  // namespace

YamlFields::YamlFields(YAML::Node node, std::string path, std::string file)
    : node_(std::move(node)), path_(std::move(path)), file_(std::move(file)) {
  if (!node_.IsMap())
    throw ConfigError(path_.empty() ? std::string("(top level)") : path_,
                      "expected a mapping, found " + describe(node_) + line_of(node_), file_);
}

bool YamlFields::has(const std::string& key) const {
  return static_cast<bool>(node_[key]);
}

std::string YamlFields::path_of(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

ConfigError YamlFields::error(const std::string& key, const std::string& detail) const {
  const YAML::Node value = node_[key];
  return ConfigError(path_of(key), detail + line_of(value ? value : node_), file_);
}

YAML::Node YamlFields::required(const std::string& key) {
  read_.insert(key);
  YAML::Node value = node_[key];
  if (!value) throw ConfigError(path_of(key), "missing" + line_of(node_), file_);
  return value;
}

YAML::Node YamlFields::node(const std::string& key) {
  read_.insert(key);
  return node_[key];
}

double YamlFields::number(const std::string& key, double minimum, double maximum) {
  const YAML::Node value = required(key);
  double parsed = 0.0;
  try {
    if (!value.IsScalar()) throw YAML::Exception(YAML::Mark(), "");
    parsed = value.as<double>();
  } catch (const YAML::Exception&) {
    throw error(key, "expected a number, found " + describe(value));
  }
  if (!std::isfinite(parsed)) throw error(key, "must be finite");
  if (parsed < minimum || parsed > maximum) {
    std::ostringstream range;
    range << "must be in [" << minimum << ", " << maximum << "], not " << parsed;
    throw error(key, range.str());
  }
  return parsed;
}

double YamlFields::number_or(const std::string& key, double fallback, double minimum,
                             double maximum) {
  if (!has(key)) {
    read_.insert(key);
    return fallback;
  }
  return number(key, minimum, maximum);
}

long long YamlFields::integer(const std::string& key, long long minimum, long long maximum) {
  const YAML::Node value = required(key);
  long long parsed = 0;
  try {
    if (!value.IsScalar()) throw YAML::Exception(YAML::Mark(), "");
    parsed = value.as<long long>();
  } catch (const YAML::Exception&) {
    throw error(key, "expected an integer, found " + describe(value));
  }
  if (parsed < minimum || parsed > maximum)
    throw error(key, "must be in [" + std::to_string(minimum) + ", " + std::to_string(maximum) +
                         "], not " + std::to_string(parsed));
  return parsed;
}

long long YamlFields::integer_or(const std::string& key, long long fallback, long long minimum,
                                 long long maximum) {
  if (!has(key)) {
    read_.insert(key);
    return fallback;
  }
  return integer(key, minimum, maximum);
}

bool YamlFields::boolean_or(const std::string& key, bool fallback) {
  if (!has(key)) {
    read_.insert(key);
    return fallback;
  }
  const YAML::Node value = required(key);
  try {
    if (!value.IsScalar()) throw YAML::Exception(YAML::Mark(), "");
    return value.as<bool>();
  } catch (const YAML::Exception&) {
    throw error(key, "expected true or false, found " + describe(value));
  }
}

std::string YamlFields::text(const std::string& key) {
  const YAML::Node value = required(key);
  if (!value.IsScalar()) throw error(key, "expected text, found " + describe(value));
  return value.Scalar();
}

std::string YamlFields::text_or(const std::string& key, const std::string& fallback) {
  if (!has(key)) {
    read_.insert(key);
    return fallback;
  }
  return text(key);
}

std::string YamlFields::choice_or(const std::string& key, const std::string& fallback,
                                  const std::vector<std::string>& choices) {
  const std::string value = text_or(key, fallback);
  for (const std::string& choice : choices)
    if (choice == value) return value;
  std::string list;
  for (const std::string& choice : choices) list += (list.empty() ? "" : ", ") + choice;
  throw error(key, "unknown value '" + value + "' (expected one of: " + list + ")");
}

std::vector<double> YamlFields::numbers(const std::string& key, std::size_t size) {
  const YAML::Node value = required(key);
  if (!value.IsSequence()) throw error(key, "expected a list of numbers, found " + describe(value));
  std::vector<double> parsed;
  for (const YAML::Node& element : value) {
    try {
      if (!element.IsScalar()) throw YAML::Exception(YAML::Mark(), "");
      parsed.push_back(element.as<double>());
    } catch (const YAML::Exception&) {
      throw error(key, "expected a list of numbers, found " + describe(element) + " in it");
    }
    if (!std::isfinite(parsed.back())) throw error(key, "values must be finite");
  }
  if (size != 0 && parsed.size() != size)
    throw error(key, "expected " + std::to_string(size) + " numbers, found " +
                         std::to_string(parsed.size()));
  if (parsed.empty()) throw error(key, "expected at least one number");
  return parsed;
}

Eigen::Vector3d YamlFields::vector3(const std::string& key) {
  const std::vector<double> values = numbers(key, 3);
  return {values[0], values[1], values[2]};
}

std::vector<Eigen::Vector3d> YamlFields::points(const std::string& key, std::size_t min_count,
                                                double max_abs) {
  const YAML::Node list = node(key);
  if (!list) throw error(key, "missing");
  if (!list.IsSequence() || list.size() < min_count)
    throw error(key,
                "expected a list of at least " + std::to_string(min_count) + " points [x, y, z]");
  std::vector<Eigen::Vector3d> result;
  for (const YAML::Node& point : list) {
    if (!point.IsSequence() || point.size() != 3) throw error(key, "each point must be [x, y, z]");
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k) {
      try {
        p[k] = point[k].as<double>();
      } catch (const YAML::Exception&) {
        throw error(key, "each point must be three numbers");
      }
      if (!std::isfinite(p[k])) throw error(key, "values must be finite");
      if (std::abs(p[k]) > max_abs)
        throw error(key, "values must be within +-" + std::to_string(max_abs));
    }
    result.push_back(p);
  }
  return result;
}

Eigen::Vector3d YamlFields::vector3_or(const std::string& key, const Eigen::Vector3d& fallback) {
  if (!has(key)) {
    read_.insert(key);
    return fallback;
  }
  return vector3(key);
}

YamlFields YamlFields::map(const std::string& key) {
  return YamlFields(required(key), path_of(key), file_);
}

std::vector<YamlFields> YamlFields::maps(const std::string& key) {
  const YAML::Node value = required(key);
  if (!value.IsSequence()) throw error(key, "expected a list, found " + describe(value));
  std::vector<YamlFields> elements;
  std::size_t index = 0;
  for (const YAML::Node& element : value)
    elements.emplace_back(element, path_of(key) + "[" + std::to_string(index++) + "]", file_);
  return elements;
}

void YamlFields::finish() const {
  for (const auto& entry : node_) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : std::string("?");
    if (read_.count(key) == 0)
      throw ConfigError(path_of(key), "unknown key" + line_of(entry.first), file_);
  }
}

YAML::Node parse_yaml(const std::string& text, const std::string& file) {
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw FormatError("invalid YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
                          std::to_string(e.mark.column + 1) + ": " + e.msg,
                      file);
  }
}

}  // namespace evmocap::io
