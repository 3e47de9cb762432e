// libFuzzer target for scenario files: parsing, validation and the motions they describe.

#include <cstddef>
#include <cstdint>
#include <evmocap/core/error.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    // Relative TUM paths resolve in a folder that holds none.
    const evmocap::sim::Scenario scenario = evmocap::sim::parse_scenario(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz", "/nonexistent");
    for (const auto& body : scenario.bodies)
      for (const double t_s : {0.0, 0.37, scenario.duration_s})
        static_cast<void>(body.motion->pose_at(t_s));
  } catch (const evmocap::Error&) {
  }
  return 0;
}
