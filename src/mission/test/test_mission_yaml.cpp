#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/mission/mission.hpp>

namespace evmocap::mission {
namespace {

const char* const kMission = R"(
name: two
d_safe_m: 0.3
corridor_half_width_m: 0.25
max_speed_mps: 1.0
mocap: markers
drones:
  - name: a
    start_m: [-0.8, 0.0, 0.0]
    path: square
    size_m: 1.0
    centre_m: [0.0, 0.0, 1.0]
  - name: b
    start_m: [0.8, 0.0, 0.0]
    waypoints_m: [[-0.8, 0.5, 0.9]]
faults:
  - {type: mocap_loss, drone: b, at_s: 5, duration_s: 0.5}
)";

std::string key_of(const std::string& text) {
  try {
    (void)parse_mission(text, "m.yaml", ".");
  } catch (const ConfigError& e) {
    return e.key();
  }
  return "(accepted)";
}

std::string with(const std::string& from, const std::string& to) {
  std::string text = kMission;
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error(from);
  return text.replace(at, from.size(), to);
}

TEST(MissionYaml, ReadsTheDronesPathsAndFaults) {
  const Mission m = parse_mission(kMission, "m.yaml", ".");
  EXPECT_EQ(m.name, "two");
  EXPECT_EQ(m.mocap, MocapKind::kMarkers);
  ASSERT_EQ(m.drones.size(), 2u);
  EXPECT_EQ(m.drones[0].path, "square");
  ASSERT_EQ(m.drones[0].waypoints_m.size(), 5u);  // the corner nearest the start first, closed
  EXPECT_NEAR(m.drones[0].waypoints_m[0].x(), -0.5, 1e-9);
  EXPECT_EQ(m.drones[1].waypoints_m.size(), 1u);
  // Each drone gets the default LEDs of its index: distinct frequencies.
  ASSERT_EQ(m.drones[1].leds.size(), 4u);
  EXPECT_DOUBLE_EQ(m.drones[0].leds[0].frequency_hz, 700.0);
  EXPECT_DOUBLE_EQ(m.drones[1].leds[0].frequency_hz, 1100.0);
  ASSERT_EQ(m.faults.size(), 1u);
  EXPECT_EQ(m.faults[0].drone, 1u);
  EXPECT_EQ(m.faults[0].kind, FaultKind::kMocapLoss);
  // The paper's camera by default: VGA, 2.8 m up, looking down.
  EXPECT_EQ(m.camera.camera.width_px, 640);
  EXPECT_NEAR(m.camera.world_from_camera.translation().z(), 2.8, 1e-12);
}

TEST(MissionYaml, EveryBadKeyIsNamed) {
  EXPECT_EQ(key_of(with("d_safe_m: 0.3\n", "")), "d_safe_m");
  EXPECT_EQ(key_of(with("max_speed_mps: 1.0", "max_speed_mps: 9")), "max_speed_mps");
  EXPECT_EQ(key_of(with("mocap: markers", "mocap: optitrack")), "mocap");
  EXPECT_EQ(key_of(with("mocap: markers", "mocap: markers\ncolour: red")), "colour");
  EXPECT_EQ(key_of(with("path: square", "path: triangle")), "drones[0].path");
  EXPECT_EQ(key_of(with("    size_m: 1.0\n", "")), "drones[0].size_m");
  EXPECT_EQ(key_of(with("    waypoints_m: [[-0.8, 0.5, 0.9]]\n", "")), "drones[1].path");
  EXPECT_EQ(key_of(with("[[-0.8, 0.5, 0.9]]", "[[-0.8, 0.5]]")), "drones[1].waypoints_m");
  EXPECT_EQ(key_of(with("start_m: [0.8, 0.0, 0.0]", "start_m: [-0.7, 0.0, 0.0]")),
            "drones[1].start_m");
  EXPECT_EQ(key_of(with("- name: b", "- name: a")), "drones[1].name");
  EXPECT_EQ(key_of(with("drone: b, at_s", "drone: c, at_s")), "faults[0].drone");
  EXPECT_EQ(key_of(with("type: mocap_loss", "type: gremlins")), "faults[0].type");
  EXPECT_EQ(key_of(with("[[-0.8, 0.5, 0.9]]", "[[-0.8, 0.5, 0.05]]")), "drones[1].waypoints_m");
  // The second vehicle and the identification: named like every other key.
  EXPECT_EQ(key_of(with("mocap: markers", "mocap: markers\nvehicle: {dynamics: warp}")),
            "vehicle.dynamics");
  EXPECT_EQ(key_of(with("mocap: markers", "mocap: markers\nvehicle: {tilt_max_deg: 80}")),
            "vehicle.tilt_max_deg");
  EXPECT_EQ(key_of(with("mocap: markers", "mocap: markers\nvehicle: {unmodelled_delay_s: -1}")),
            "vehicle.unmodelled_delay_s");
  EXPECT_EQ(key_of(with("mocap: markers", "mocap: markers\nplanner: {identify_response: maybe}")),
            "planner.identify_response");
  EXPECT_THROW((void)parse_mission("drones: [", "m.yaml", "."), FormatError);
}

TEST(MissionYaml, TheDefaultLayoutsEndAtSixDrones) {
  EXPECT_EQ(default_leds(5)[3].frequency_hz, 3000.0);
  EXPECT_THROW((void)default_leds(6), ConfigError);
}

}  // namespace
}  // namespace evmocap::mission
