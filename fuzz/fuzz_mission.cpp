// libFuzzer target for mission files: every key checked, the corridors they make built; a bad
// file must be one evmocap::Error, never a crash or a hang.

#include <cstddef>
#include <cstdint>
#include <evmocap/core/error.hpp>
#include <evmocap/mission/mission.hpp>
#include <evmocap/plan/path.hpp>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const evmocap::mission::Mission mission = evmocap::mission::parse_mission(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz", "/nonexistent");
    for (const auto& drone : mission.drones) {
      std::vector<Eigen::Vector3d> path{drone.start_m};
      path.insert(path.end(), drone.waypoints_m.begin(), drone.waypoints_m.end());
      const evmocap::plan::Corridor corridor(path, mission.corridor_half_width_m);
      static_cast<void>(corridor.nearest(path.back()));
      static_cast<void>(corridor.point_at(0.5 * corridor.length_m()));
    }
  } catch (const evmocap::Error&) {
  }
  return 0;
}
