#pragma once

/// @file
/// @brief The Tello SDK 2.0 text protocol: commands parsed from their bytes, the state datagram
/// written and read. Pure functions; the sockets are in tello_link.hpp.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace evmocap::fleet {

enum class TelloVerb : std::uint8_t {
  kCommand,  ///< enter SDK mode
  kTakeoff,
  kLand,
  kStop,       ///< hover in place
  kEmergency,  ///< motors off
  kMove,       ///< up/down/left/right/forward/back X (cm): arguments[0..2] = right, forward, up
  kRotate,     ///< cw/ccw X (deg): arguments[0] = degrees, counter-clockwise positive
  kGo,         ///< go X Y Z SPEED: forward, left, up (cm), speed (cm/s)
  kSpeed,      ///< speed X (cm/s)
  kRc,         ///< rc A B C D: right, forward, up, clockwise yaw, each -100..100
  kQuery,      ///< a read command ending in '?': text holds it
};

struct TelloCommand {
  TelloVerb verb{TelloVerb::kCommand};
  std::array<int, 4> arguments{};
  std::string text;  ///< the query (kQuery)
};

/// @brief What a datagram says, or why it is not a command (the reason the drone replies
/// `error <reason>` with, or for rc, silently drops).
struct TelloParse {
  std::optional<TelloCommand> command;
  std::string error;
};

/// @return the command in `datagram` (ASCII, trailing whitespace allowed), range-checked the
/// way SDK 2.0 states the ranges.
[[nodiscard]] TelloParse parse_tello_command(std::string_view datagram);

/// @return the SDK text of an rc command; each value is clamped to -100..100.
[[nodiscard]] std::string format_rc(int right, int forward, int up, int yaw_clockwise);

/// @brief The fields of an SDK 2.0 state datagram (mission pad fields as without a pad).
struct TelloState {
  int pitch_deg{0}, roll_deg{0}, yaw_deg{0};
  int vgx{0}, vgy{0}, vgz{0};  ///< dm/s, the drone's own axes as clients read them
  int templ_c{60}, temph_c{63};
  int tof_cm{10}, h_cm{0};
  int battery_percent{100};
  double baro_m{0.0};
  int time_s{0};
  double agx{0.0}, agy{0.0}, agz{-1000.0};  ///< 0.001 g
};

/// @return the datagram, `key:value;` pairs ending in "\r\n".
[[nodiscard]] std::string format_tello_state(const TelloState& state);
/// @return the state in a datagram (SDK 1.3 datagrams without pad fields too), or nullopt when
/// a needed field is missing or not a number.
[[nodiscard]] std::optional<TelloState> parse_tello_state(std::string_view datagram);

}  // namespace evmocap::fleet
