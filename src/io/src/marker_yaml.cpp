#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/marker_yaml.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/yaml_fields.hpp>
#include <limits>
#include <set>
#include <sstream>

namespace evmocap::io {

MarkerModel parse_marker_yaml(const std::string& text, const std::string& file) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  YamlFields top(parse_yaml(text, file), "", file);
  MarkerModel model;
  std::set<std::string> names;
  for (YamlFields& body_fields : top.maps("bodies")) {
    MarkerBody body;
    body.name = body_fields.text("name");
    if (body.name.empty()) throw body_fields.error("name", "must not be empty");
    if (!names.insert(body.name).second)
      throw body_fields.error("name", "body '" + body.name + "' is named twice");
    std::set<long long> ids;
    // "markers" is the contract's key; "leds" is accepted as well.
    const std::string list_key =
        body_fields.has("markers") || !body_fields.has("leds") ? "markers" : "leds";
    for (YamlFields& led_fields : body_fields.maps(list_key)) {
      MarkerLed led;
      const long long id = led_fields.integer("id", 0, std::numeric_limits<int>::max());
      if (!ids.insert(id).second)
        throw led_fields.error("id", "LED id " + std::to_string(id) + " is used twice");
      led.id = static_cast<int>(id);
      led.frequency_hz = led_fields.number("frequency_hz", 0.0, kInf);
      if (!(led.frequency_hz > 0.0)) throw led_fields.error("frequency_hz", "must be > 0");
      led.position_m = led_fields.vector3("position_m");
      if (led_fields.has("code")) {
        const std::string code = led_fields.text("code");
        for (const char bit : code) {
          if (bit != '0' && bit != '1')
            throw led_fields.error("code",
                                   "a blink code is a string of 0 and 1, got '" + code + "'");
          led.code.push_back(bit == '1');
        }
        if (led.code.empty()) throw led_fields.error("code", "must not be empty");
      }
      body.leds.push_back(led);
    }
    if (body.leds.empty()) throw body_fields.error(list_key, "a body needs at least one marker");
    model.bodies.push_back(std::move(body));
  }
  if (model.bodies.empty()) throw top.error("bodies", "expected at least one body");
  return model;
}

MarkerModel read_marker_yaml(const std::filesystem::path& path) {
  return parse_marker_yaml(read_text_file(path), path.string());
}

std::string to_marker_yaml(const MarkerModel& model) {
  std::ostringstream out;
  out.precision(9);
  out << "# evmocap marker model: LED positions in the body frame\nbodies:\n";
  for (const MarkerBody& body : model.bodies) {
    out << "  - name: \"" << body.name << "\"\n    markers:\n";
    for (const MarkerLed& led : body.leds) {
      out << "      - {id: " << led.id << ", frequency_hz: " << led.frequency_hz
          << ", position_m: [" << led.position_m.x() << ", " << led.position_m.y() << ", "
          << led.position_m.z() << "]";
      if (!led.code.empty()) {
        out << ", code: \"";
        for (const bool bit : led.code) out << (bit ? '1' : '0');
        out << '"';
      }
      out << "}\n";
    }
  }
  return out.str();
}

void write_marker_yaml(const MarkerModel& model, const std::filesystem::path& path) {
  write_text_file(path, to_marker_yaml(model));
}

}  // namespace evmocap::io
