#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/yaml_fields.hpp>
#include <evmocap/mission/mission.hpp>
#include <evmocap/plan/path.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <limits>
#include <numbers>
#include <set>

namespace evmocap::mission {
namespace {

using io::YamlFields;
constexpr double kDeg = std::numbers::pi / 180.0;

}  // namespace

std::string to_string(MocapKind kind) {
  switch (kind) {
    case MocapKind::kTruth:
      return "truth";
    case MocapKind::kMarkers:
      return "markers";
    default:
      return "markerless";
  }
}

sim::SensorConfig ceiling_vga() {
  const sim::SensorPreset preset = sim::sensor_preset("prophesee-gen3-vga");
  sim::SensorConfig sensor;
  sensor.preset = preset.name;
  sensor.camera = preset.camera;
  sensor.pixel = preset.pixel;
  sensor.noise = preset.noise;
  sensor.readout = preset.readout;
  sensor.world_from_camera = sim::look_at({0.0, 0.0, 2.8}, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0});
  return sensor;
}

sim::FrameConfig tello_frame() {
  sim::FrameConfig frame;
  frame.arm_length_m = 0.05;
  frame.arm_width_m = 0.012;
  frame.hub_radius_m = 0.035;
  frame.propeller_radius_m = 0.038;
  frame.propeller_height_m = 0.012;
  frame.blades = 2;
  frame.rotor_hz = 250.0;
  frame.frame_albedo = 0.3;
  frame.blade_albedo = 0.35;
  return frame;
}

std::vector<sim::LedConfig> default_leds(std::size_t index) {
  constexpr std::size_t kLayouts = 6;
  if (index >= kLayouts)
    throw ConfigError("drones", "the default LED layouts tell " + std::to_string(kLayouts) +
                                    " drones apart; give the others `leds`");
  const double corners[4][2] = {{0.035, 0.035}, {-0.035, 0.035}, {-0.035, -0.035}, {0.035, -0.035}};
  std::vector<sim::LedConfig> leds;
  for (int k = 0; k < 4; ++k) {
    sim::LedConfig led;
    led.id = k;
    led.position_m = {corners[k][0], corners[k][1], 0.016};
    led.direction = {0.0, 0.0, 1.0};
    led.frequency_hz = 700.0 + 100.0 * static_cast<double>(4 * index + static_cast<std::size_t>(k));
    led.intensity_lux = 60000.0;
    led.half_angle_deg = 50.0;
    leds.push_back(led);
  }
  return leds;
}

Mission parse_mission(const std::string& text, const std::string& file,
                      const std::filesystem::path& folder) {
  YamlFields top(io::parse_yaml(text, file), "", file);
  Mission m;
  m.name = top.text_or("name", m.name);
  m.seed = static_cast<std::uint64_t>(
      top.integer_or("seed", 1, 0, std::numeric_limits<long long>::max()));
  m.d_safe_m = top.number("d_safe_m", 0.0, 100.0);
  m.corridor_half_width_m = top.number("corridor_half_width_m", 0.01, 100.0);
  m.max_speed_mps = top.number("max_speed_mps", 0.05, 8.0);
  const std::string mocap = top.choice_or("mocap", "truth", {"truth", "markers", "markerless"});
  m.mocap = mocap == "markers"      ? MocapKind::kMarkers
            : mocap == "markerless" ? MocapKind::kMarkerless
                                    : MocapKind::kTruth;
  m.detector = top.choice_or("detector", m.detector, {"rotor", "cnn"});
  m.model = top.text_or("model", "");
  if (!m.model.empty() && std::filesystem::path(m.model).is_relative())
    m.model = (folder / m.model).string();
  m.max_duration_s = top.number_or("max_duration_s", m.max_duration_s, 1.0, 3600.0);
  m.takeoff_height_m = top.number_or("takeoff_height_m", m.takeoff_height_m, 0.2, 10.0);
  m.landing_approach_m = top.number_or("landing_approach_m", m.landing_approach_m, 0.05, 10.0);
  m.drone_radius_m = top.number_or("drone_radius_m", m.drone_radius_m, 0.0, 5.0);
  if (top.has("camera")) {
    std::string format;
    m.camera = sim::read_sensor(top.map("camera"), m.seed, folder, format);
  } else {
    m.camera = ceiling_vga();
  }
  m.vehicle.max_speed_mps = 8.0;
  m.vehicle.takeoff_height_m = m.takeoff_height_m;
  if (top.has("vehicle")) {
    YamlFields v = top.map("vehicle");
    fleet::QuadrotorConfig& c = m.vehicle;
    c.max_speed_mps = v.number_or("max_speed_mps", c.max_speed_mps, 0.1, 30.0);
    c.max_acceleration_mps2 =
        v.number_or("max_acceleration_mps2", c.max_acceleration_mps2, 0.1, 50.0);
    c.response_time_s = v.number_or("response_time_s", c.response_time_s, 0.01, 5.0);
    c.command_delay_s = v.number_or("command_delay_s", c.command_delay_s, 0.0, 2.0);
    c.dynamics = v.choice_or("dynamics", "first_order", {"first_order", "tilt"}) == "tilt"
                     ? fleet::QuadrotorDynamics::kTilt
                     : fleet::QuadrotorDynamics::kFirstOrder;
    c.tilt_max_rad =
        v.number_or("tilt_max_deg", c.tilt_max_rad * 180.0 / M_PI, 1.0, 60.0) * M_PI / 180.0;
    c.attitude_time_s = v.number_or("attitude_time_s", c.attitude_time_s, 0.005, 2.0);
    c.attitude_damping = v.number_or("attitude_damping", c.attitude_damping, 0.05, 5.0);
    c.drag_per_s = v.number_or("drag_per_s", c.drag_per_s, 0.0, 10.0);
    m.unmodelled_delay_s = v.number_or("unmodelled_delay_s", m.unmodelled_delay_s, 0.0, 1.0);
    c.wind.drift_sigma_mps = v.number_or("drift_sigma_mps", c.wind.drift_sigma_mps, 0.0, 5.0);
    c.wind.gust_sigma_mps = v.number_or("gust_sigma_mps", c.wind.gust_sigma_mps, 0.0, 10.0);
    c.wind.steady_mps = v.vector3_or("wind_mps", c.wind.steady_mps);
    v.finish();
  }
  if (m.max_speed_mps > m.vehicle.max_speed_mps)
    throw top.error("max_speed_mps", "is above the vehicle's maximum speed");
  if (top.has("planner")) {
    YamlFields p = top.map("planner");
    MissionPlanner& c = m.planner;
    c.step_s = p.number_or("step_s", c.step_s, 0.02, 1.0);
    c.horizon_steps = static_cast<int>(p.integer_or("horizon_steps", c.horizon_steps, 2, 100));
    c.cruise_fraction = p.number_or("cruise_fraction", c.cruise_fraction, 0.05, 1.0);
    c.margin_m = p.number_or("margin_m", c.margin_m, 0.0, 10.0);
    c.max_solve_ms = p.number_or("max_solve_ms", c.max_solve_ms, 0.1, 1000.0);
    c.identify_response = p.boolean_or("identify_response", c.identify_response);
    p.finish();
  }
  std::set<std::string> names;
  for (YamlFields& d : top.maps("drones")) {
    MissionDrone drone;
    drone.name = d.text("name");
    if (drone.name.empty() || drone.name.find_first_of("/\\ \t\n,") != std::string::npos)
      throw d.error("name", "must be a non-empty word (it names files)");
    if (!names.insert(drone.name).second) throw d.error("name", "'" + drone.name + "' twice");
    drone.start_m = d.vector3("start_m");
    drone.yaw_rad = d.number_or("yaw_deg", 0.0, -360.0, 360.0) * kDeg;
    drone.priority = static_cast<int>(d.integer_or("priority", 0, -1000, 1000));
    const bool has_path = d.has("path");
    const bool has_waypoints = d.has("waypoints_m");
    if (has_path == has_waypoints)
      throw d.error(has_path ? "waypoints_m" : "path", "give either path or waypoints_m");
    const Eigen::Vector3d takeoff(drone.start_m.x(), drone.start_m.y(),
                                  drone.start_m.z() + m.takeoff_height_m);
    if (has_waypoints) {
      drone.path = "waypoints";
      drone.waypoints_m = d.points("waypoints_m", 1, 1e4);
    } else {
      drone.path = d.choice_or("path", "square", {"square", "circle", "lawnmower", "spline"});
      const double size_m = d.number("size_m", 0.05, 1000.0);
      const Eigen::Vector3d centre = d.vector3_or("centre_m", takeoff);
      const int lanes = static_cast<int>(d.integer_or("lanes", 3, 2, 100));
      drone.waypoints_m =
          plan::shape_waypoints(plan::path_shape(drone.path), centre, size_m, takeoff, lanes);
    }
    for (const Eigen::Vector3d& p : drone.waypoints_m)
      if (p.z() < drone.start_m.z() + 0.1)
        throw d.error(has_waypoints ? "waypoints_m" : "centre_m",
                      "waypoints must be at least 0.1 m above the ground");
    if (d.has("leds"))
      for (YamlFields& led : d.maps("leds")) drone.leds.push_back(sim::read_led(led));
    d.finish();
    m.drones.push_back(std::move(drone));
  }
  if (m.drones.empty()) throw top.error("drones", "a mission needs at least one drone");
  // On the ground too, two drones closer than d_safe count as a violation: starts and landing
  // spots (below the last waypoints) must keep it.
  const double apart_m = std::max(m.d_safe_m, 2.0 * m.drone_radius_m);
  for (std::size_t i = 0; i < m.drones.size(); ++i)
    for (std::size_t j = i + 1; j < m.drones.size(); ++j) {
      const MissionDrone& a = m.drones[i];
      const MissionDrone& b = m.drones[j];
      if ((a.start_m - b.start_m).norm() < apart_m)
        throw ConfigError("drones[" + std::to_string(j) + "].start_m",
                          "starts closer than d_safe (or two drone radii) to " + a.name, file);
      if ((a.waypoints_m.back() - b.waypoints_m.back()).head<2>().norm() < apart_m)
        throw ConfigError("drones[" + std::to_string(j) + "].waypoints_m",
                          "lands closer than d_safe (or two drone radii) to " + a.name, file);
    }
  if (top.has("faults")) {
    for (YamlFields& f : top.maps("faults")) {
      Fault fault;
      const std::string kind =
          f.choice_or("type", "mocap_loss", {"mocap_loss", "link_loss", "wind"});
      fault.kind = kind == "link_loss" ? FaultKind::kLinkLoss
                   : kind == "wind"    ? FaultKind::kWind
                                       : FaultKind::kMocapLoss;
      const std::string name = f.text("drone");
      const auto it = std::find_if(m.drones.begin(), m.drones.end(),
                                   [&](const MissionDrone& d) { return d.name == name; });
      if (it == m.drones.end()) throw f.error("drone", "no drone is called '" + name + "'");
      fault.drone = static_cast<std::size_t>(it - m.drones.begin());
      fault.at_s = f.number("at_s", 0.0, 3600.0);
      fault.duration_s = f.number_or("duration_s", 0.0, 0.0, 3600.0);
      if (fault.kind == FaultKind::kWind) {
        fault.wind_mps = f.vector3("velocity_mps");
        fault.gust_sigma_mps = f.number_or("gust_sigma_mps", 0.0, 0.0, 10.0);
      }
      f.finish();
      m.faults.push_back(fault);
    }
  }
  top.finish();
  if (m.mocap == MocapKind::kMarkers)
    for (std::size_t i = 0; i < m.drones.size(); ++i)
      if (m.drones[i].leds.empty()) {
        try {
          m.drones[i].leds = default_leds(i);
        } catch (const ConfigError& e) {
          throw ConfigError("drones[" + std::to_string(i) + "].leds", e.detail(), file);
        }
      }
  return m;
}

Mission load_mission(const std::filesystem::path& path) {
  return parse_mission(io::read_text_file(path), path.string(), path.parent_path());
}

}  // namespace evmocap::mission
