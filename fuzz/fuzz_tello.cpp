// libFuzzer target for the Tello SDK text protocol: every datagram the drone or the host may be
// sent, parsed both ways and handed to the emulated firmware, which must answer or drop it.

#include <cstddef>
#include <cstdint>
#include <evmocap/fleet/tello_emulator.hpp>
#include <evmocap/fleet/tello_protocol.hpp>
#include <string_view>
#include <vector>

namespace {

void check(bool condition) {
  if (!condition) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace evmocap::fleet;
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  TelloFirmware firmware(Quadrotor(QuadrotorConfig{}, Eigen::Vector3d::Zero(), 0.0, 1));
  std::vector<TelloReply> replies;
  std::uint64_t token = 0;
  std::size_t begin = 0;
  while (begin <= input.size()) {
    const std::size_t end = std::min(input.find('\n', begin), input.size());
    const std::string_view datagram = input.substr(begin, end - begin);
    begin = end + 1;

    const TelloParse parsed = parse_tello_command(datagram);
    check(parsed.command.has_value() != !parsed.error.empty());
    if (parsed.command && parsed.command->verb == TelloVerb::kRc) {
      const auto& a = parsed.command->arguments;
      const TelloParse again = parse_tello_command(format_rc(a[0], a[1], a[2], a[3]));
      check(again.command && again.command->arguments == a);
    }
    if (const auto state = parse_tello_state(datagram)) {
      const auto again = parse_tello_state(format_tello_state(*state));
      check(again && again->h_cm == state->h_cm && again->vgx == state->vgx &&
            again->battery_percent == state->battery_percent);
    }
    static_cast<void>(firmware.handle(datagram, ++token));
    firmware.step(0.05, replies);
    for (const TelloReply& reply : replies) check(!reply.text.empty());
    replies.clear();
  }
  // The drone ends somewhere finite whatever it was told.
  check(firmware.drone().pose().translation().allFinite());
  return 0;
}
