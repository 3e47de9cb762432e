#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_model_file.hpp>
#include <nlohmann/json.hpp>
#include <type_traits>

namespace evmocap::detect {
namespace {

template <class T>
T field(const nlohmann::json& header, const char* key, const std::string& file,
        std::size_t offset) {
  const auto it = header.find(key);
  if (it == header.end())
    throw FormatError(std::string("the model's header has no '") + key + "'", file, offset);
  // Integers must be JSON integers (a float cast to an int out of its range is undefined).
  bool fits = true;
  if constexpr (std::is_integral_v<T>) {
    fits = it->is_number_integer() &&
           (it->is_number_unsigned() ? it->get<std::uint64_t>() <= 1'000'000'000u
                                     : it->get<std::int64_t>() >= -1'000'000'000 &&
                                           it->get<std::int64_t>() <= 1'000'000'000);
  } else if constexpr (std::is_floating_point_v<T>) {
    fits = it->is_number();
  }
  if (!fits)
    throw FormatError(std::string("the model's header has a bad '") + key + "'", file, offset);
  try {
    return it->get<T>();
  } catch (const nlohmann::json::exception&) {
    throw FormatError(std::string("the model's header has a bad '") + key + "'", file, offset);
  }
}

}  // namespace

std::string serialise_cnn_model_header(const CnnModelHeader& header) {
  nlohmann::ordered_json json;
  json["format_version"] = header.format_version;
  json["architecture"] = header.architecture;
  json["sensor_width_px"] = header.sensor.width;
  json["sensor_height_px"] = header.sensor.height;
  json["downscale"] = header.downscale;
  json["window_us"] = header.window_us;
  json["input_channels"] = header.input_channels;
  json["width"] = header.width;
  json["size_scale_px"] = header.size_scale_px;
  json["training"] = nlohmann::ordered_json::parse(header.training_json);
  return std::string(kCnnModelMagic) + "\n" + json.dump() + "\n";
}

CnnModelHeader parse_cnn_model_header(std::string_view bytes, const std::string& file,
                                      std::size_t& weights_offset) {
  const std::size_t magic_end = bytes.find('\n');
  if (magic_end == std::string_view::npos || bytes.substr(0, magic_end) != kCnnModelMagic)
    throw FormatError("not an evmocap CNN detector model (it does not start with '" +
                          std::string(kCnnModelMagic) + "')",
                      file, 0);
  const std::size_t json_begin = magic_end + 1;
  const std::size_t json_end = bytes.find('\n', json_begin);
  if (json_end == std::string_view::npos)
    throw FormatError("the model's header line is cut short", file, json_begin);
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(bytes.substr(json_begin, json_end - json_begin));
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(std::string("the model's header is not JSON: ") + e.what(), file, json_begin);
  }
  if (!json.is_object())
    throw FormatError("the model's header is not a JSON object", file, json_begin);
  CnnModelHeader header;
  header.format_version = field<int>(json, "format_version", file, json_begin);
  if (header.format_version != kCnnModelFormatVersion)
    throw FormatError("model format version " + std::to_string(header.format_version) +
                          "; this evmocap reads version " + std::to_string(kCnnModelFormatVersion),
                      file, json_begin);
  header.architecture = field<std::string>(json, "architecture", file, json_begin);
  if (header.architecture != "centre-net-lite")
    throw FormatError("unknown architecture '" + header.architecture + "'", file, json_begin);
  const auto width_px = field<int>(json, "sensor_width_px", file, json_begin);
  const auto height_px = field<int>(json, "sensor_height_px", file, json_begin);
  if (width_px < 1 || width_px > 65535 || height_px < 1 || height_px > 65535)
    throw FormatError("the model's sensor size is not one", file, json_begin);
  header.sensor = {static_cast<std::uint16_t>(width_px), static_cast<std::uint16_t>(height_px)};
  header.downscale = field<int>(json, "downscale", file, json_begin);
  header.window_us = field<std::int64_t>(json, "window_us", file, json_begin);
  header.input_channels = field<int>(json, "input_channels", file, json_begin);
  header.width = field<int>(json, "width", file, json_begin);
  header.size_scale_px = field<double>(json, "size_scale_px", file, json_begin);
  if (header.downscale < 1 || header.downscale > 64 || header.window_us <= 0 ||
      header.window_us > 10'000'000 || header.input_channels < 1 || header.input_channels > 64 ||
      header.width < 1 || header.width > 1024 || !(header.size_scale_px > 0.0))
    throw FormatError("the model's header has a value out of range", file, json_begin);
  const auto training = json.find("training");
  header.training_json = training == json.end() ? "{}" : training->dump();
  weights_offset = json_end + 1;
  return header;
}

}  // namespace evmocap::detect
