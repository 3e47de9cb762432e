#include <algorithm>
#include <charconv>
#include <cstdio>
#include <evmocap/fleet/tello_protocol.hpp>
#include <map>
#include <vector>

namespace evmocap::fleet {
namespace {

std::vector<std::string_view> split_words(std::string_view text) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() &&
           (text[i] == ' ' || text[i] == '\t' || text[i] == '\r' || text[i] == '\n'))
      ++i;
    const std::size_t begin = i;
    while (i < text.size() &&
           !(text[i] == ' ' || text[i] == '\t' || text[i] == '\r' || text[i] == '\n'))
      ++i;
    if (i > begin) words.push_back(text.substr(begin, i - begin));
  }
  return words;
}

std::optional<int> to_int(std::string_view word) {
  int value = 0;
  const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
  if (ec != std::errc() || end != word.data() + word.size()) return std::nullopt;
  return value;
}

TelloParse fail(std::string reason) {
  return {std::nullopt, std::move(reason)};
}

TelloParse ok(TelloVerb verb, std::array<int, 4> arguments = {}) {
  TelloCommand command;
  command.verb = verb;
  command.arguments = arguments;
  return {command, {}};
}

}  // namespace

TelloParse parse_tello_command(std::string_view datagram) {
  if (datagram.size() > 256) return fail("Command too long");
  for (const char c : datagram)
    if (static_cast<unsigned char>(c) >= 128 || (c < 32 && c != '\r' && c != '\n' && c != '\t'))
      return fail("Not ASCII");
  const std::vector<std::string_view> words = split_words(datagram);
  if (words.empty()) return fail("Empty command");
  const std::string_view verb = words[0];
  const std::size_t argc = words.size() - 1;
  const auto no_arguments = [&](TelloVerb v) {
    return argc == 0 ? ok(v) : fail("Unexpected argument");
  };
  if (verb == "command") return no_arguments(TelloVerb::kCommand);
  if (verb == "takeoff") return no_arguments(TelloVerb::kTakeoff);
  if (verb == "land") return no_arguments(TelloVerb::kLand);
  if (verb == "stop") return no_arguments(TelloVerb::kStop);
  if (verb == "emergency") return no_arguments(TelloVerb::kEmergency);
  if (verb == "flip") {
    if (argc != 1 || words[1].size() != 1 ||
        std::string_view("lrfb").find(words[1][0]) == std::string_view::npos)
      return fail("Out of range");
    return fail("Flips are not emulated");  // a mocap-guided flight never asks for one
  }
  std::array<int, 4> numbers{};
  for (std::size_t i = 0; i < argc && i < 4; ++i) {
    const auto value = to_int(words[i + 1]);
    if (!value) return fail("Not a number: " + std::string(words[i + 1]));
    numbers[i] = *value;
  }
  if (!verb.empty() && verb.back() == '?') {
    if (argc != 0) return fail("Unexpected argument");
    static const char* const kQueries[] = {"speed?", "battery?", "time?", "wifi?", "sdk?", "sn?"};
    if (std::find(std::begin(kQueries), std::end(kQueries), verb) == std::end(kQueries))
      return fail("Unknown command");
    TelloParse parse = ok(TelloVerb::kQuery);
    parse.command->text = std::string(verb);
    return parse;
  }
  struct Move {
    const char* name;
    int right, forward, up;
  };
  static const Move kMoves[] = {{"up", 0, 0, 1},    {"down", 0, 0, -1},   {"left", -1, 0, 0},
                                {"right", 1, 0, 0}, {"forward", 0, 1, 0}, {"back", 0, -1, 0}};
  for (const Move& move : kMoves) {
    if (verb != move.name) continue;
    if (argc != 1) return fail("Expected one argument");
    if (numbers[0] < 20 || numbers[0] > 500) return fail("Out of range");
    return ok(TelloVerb::kMove,
              {move.right * numbers[0], move.forward * numbers[0], move.up * numbers[0], 0});
  }
  if (verb == "cw" || verb == "ccw") {
    if (argc != 1) return fail("Expected one argument");
    if (numbers[0] < 1 || numbers[0] > 360) return fail("Out of range");
    return ok(TelloVerb::kRotate, {verb == "ccw" ? numbers[0] : -numbers[0], 0, 0, 0});
  }
  if (verb == "go") {
    if (argc != 4) return fail("Expected four arguments");
    for (int i = 0; i < 3; ++i)
      if (numbers[static_cast<std::size_t>(i)] < -500 || numbers[static_cast<std::size_t>(i)] > 500)
        return fail("Out of range");
    if (std::abs(numbers[0]) <= 20 && std::abs(numbers[1]) <= 20 && std::abs(numbers[2]) <= 20)
      return fail("Out of range");
    if (numbers[3] < 10 || numbers[3] > 100) return fail("Out of range");
    return ok(TelloVerb::kGo, numbers);
  }
  if (verb == "speed") {
    if (argc != 1) return fail("Expected one argument");
    if (numbers[0] < 10 || numbers[0] > 100) return fail("Out of range");
    return ok(TelloVerb::kSpeed, numbers);
  }
  if (verb == "rc") {
    if (argc != 4) return fail("Expected four arguments");
    for (const int value : numbers)
      if (value < -100 || value > 100) return fail("Out of range");
    return ok(TelloVerb::kRc, numbers);
  }
  return fail("Unknown command");
}

std::string format_rc(int right, int forward, int up, int yaw_clockwise) {
  const auto c = [](int v) { return std::clamp(v, -100, 100); };
  return "rc " + std::to_string(c(right)) + " " + std::to_string(c(forward)) + " " +
         std::to_string(c(up)) + " " + std::to_string(c(yaw_clockwise));
}

std::string format_tello_state(const TelloState& s) {
  char text[400];
  std::snprintf(text, sizeof text,
                "mid:-1;x:0;y:0;z:0;mpry:0,0,0;pitch:%d;roll:%d;yaw:%d;vgx:%d;vgy:%d;vgz:%d;"
                "templ:%d;temph:%d;tof:%d;h:%d;bat:%d;baro:%.2f;time:%d;agx:%.2f;agy:%.2f;"
                "agz:%.2f;\r\n",
                s.pitch_deg, s.roll_deg, s.yaw_deg, s.vgx, s.vgy, s.vgz, s.templ_c, s.temph_c,
                s.tof_cm, s.h_cm, s.battery_percent, s.baro_m, s.time_s, s.agx, s.agy, s.agz);
  return text;
}

std::optional<TelloState> parse_tello_state(std::string_view datagram) {
  std::map<std::string, std::string, std::less<>> fields;
  std::size_t i = 0;
  while (i < datagram.size()) {
    const std::size_t end = std::min(datagram.find(';', i), datagram.size());
    const std::string_view pair = datagram.substr(i, end - i);
    const std::size_t colon = pair.find(':');
    if (colon != std::string_view::npos)
      fields.emplace(std::string(pair.substr(0, colon)), std::string(pair.substr(colon + 1)));
    i = end + 1;
  }
  TelloState state;
  bool complete = true;
  const auto read_int = [&](const char* key, int& out) {
    const auto it = fields.find(key);
    const auto value = it == fields.end() ? std::nullopt : to_int(it->second);
    if (value)
      out = *value;
    else
      complete = false;
  };
  const auto read_double = [&](const char* key, double& out) {
    const auto it = fields.find(key);
    if (it == fields.end()) {
      complete = false;
      return;
    }
    const std::string& text = it->second;
    double value = 0.0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || end != text.data() + text.size())
      complete = false;
    else
      out = value;
  };
  read_int("pitch", state.pitch_deg);
  read_int("roll", state.roll_deg);
  read_int("yaw", state.yaw_deg);
  read_int("vgx", state.vgx);
  read_int("vgy", state.vgy);
  read_int("vgz", state.vgz);
  read_int("templ", state.templ_c);
  read_int("temph", state.temph_c);
  read_int("tof", state.tof_cm);
  read_int("h", state.h_cm);
  read_int("bat", state.battery_percent);
  read_double("baro", state.baro_m);
  read_int("time", state.time_s);
  read_double("agx", state.agx);
  read_double("agy", state.agy);
  read_double("agz", state.agz);
  if (!complete) return std::nullopt;
  return state;
}

}  // namespace evmocap::fleet
