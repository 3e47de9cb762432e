#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/io/yaml_fields.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <limits>
#include <numbers>

namespace evmocap::sim {
namespace {

using io::YamlFields;
constexpr double kDeg = std::numbers::pi / 180.0;

void read_pixel(YamlFields f, PixelConfig& p) {
  p.threshold_on = f.number_or("threshold_on", p.threshold_on, 1e-3, 5.0);
  p.threshold_off = f.number_or("threshold_off", p.threshold_off, 1e-3, 5.0);
  p.threshold_sigma = f.number_or("threshold_sigma", p.threshold_sigma, 0.0, 1.0);
  p.refractory_us = f.number_or("refractory_us", p.refractory_us, 0.0, 1e6);
  p.cutoff_max_hz = f.number_or("cutoff_max_hz", p.cutoff_max_hz, 1.0, 1e6);
  p.cutoff_half_lux = f.number_or("cutoff_half_lux", p.cutoff_half_lux, 1e-6, 1e9);
  p.dark_lux = f.number_or("dark_lux", p.dark_lux, 1e-9, 1e6);
  p.latency_us = f.number_or("latency_us", p.latency_us, 0.0, 1e6);
  p.latency_jitter_us = f.number_or("latency_jitter_us", p.latency_jitter_us, 0.0, 1e5);
  f.finish();
}

void read_noise(YamlFields f, NoiseConfig& n) {
  n.leak_hz = f.number_or("leak_hz", n.leak_hz, 0.0, 1e4);
  n.leak_sigma = f.number_or("leak_sigma", n.leak_sigma, 0.0, 3.0);
  n.shot_hz = f.number_or("shot_hz", n.shot_hz, 0.0, 1e4);
  n.shot_reference_lux = f.number_or("shot_reference_lux", n.shot_reference_lux, 1e-6, 1e9);
  n.hot_pixels = static_cast<int>(f.integer_or("hot_pixels", n.hot_pixels, 0, 1 << 24));
  n.hot_pixel_hz = f.number_or("hot_pixel_hz", n.hot_pixel_hz, 0.0, 1e6);
  f.finish();
}

void read_camera(YamlFields f, CameraModel::Config& c) {
  c.width_px = static_cast<std::uint32_t>(f.integer_or("width_px", c.width_px, 1, 4096));
  c.height_px = static_cast<std::uint32_t>(f.integer_or("height_px", c.height_px, 1, 4096));
  c.fx_px = f.number_or("fx_px", c.fx_px, 1e-3, 1e6);
  c.fy_px = f.number_or("fy_px", c.fy_px, 1e-3, 1e6);
  c.cx_px = f.number_or("cx_px", c.cx_px, -1e5, 1e5);
  c.cy_px = f.number_or("cy_px", c.cy_px, -1e5, 1e5);
  if (f.has("distortion_model")) {
    const std::string name = f.text("distortion_model");
    const auto model = distortion_model_from_string(name);
    if (!model) throw f.error("distortion_model", "unknown model '" + name + "'");
    c.distortion = *model;
  }
  if (f.has("distortion_coefficients"))
    c.coefficients = f.numbers("distortion_coefficients");
  else if (f.has("distortion_model"))
    c.coefficients.clear();
  f.finish();
}

MotionPtr read_motion(YamlFields f, std::uint64_t seed, const std::filesystem::path& folder,
                      const RigidTransform& world_from_camera) {
  const std::string type = f.choice_or(
      "type", "hover",
      {"hover", "spline", "polyline", "square", "lawnmower", "circle", "figure8", "tum"});
  PathOptions options;
  options.yaw_rad = f.number_or("yaw_deg", 0.0, -3600.0, 3600.0) * kDeg;
  options.yaw_mode = f.choice_or("yaw_mode", "fixed", {"fixed", "heading"}) == "heading"
                         ? YawMode::kHeading
                         : YawMode::kFixed;
  options.tilt = f.boolean_or("tilt", true);
  MotionPtr motion;
  if (type == "hover") {
    motion = make_hover(f.vector3("position_m"), f.number_or("drift_m", 0.02, 0.0, 10.0),
                        f.number_or("drift_hz", 0.3, 0.0, 100.0), seed, options);
  } else if (type == "spline") {
    auto waypoints = f.points("waypoints_m", 2);
    const double speed = f.number("speed_mps", 1e-3, 100.0);
    motion =
        make_spline(std::move(waypoints), speed, f.number_or("start_s", 0.0, 0.0, 1e5), options);
  } else if (type == "polyline" || type == "square" || type == "lawnmower") {
    std::vector<Eigen::Vector3d> corners;
    bool loop = false;
    if (type == "polyline") {
      corners = f.points("points_m", 2);
      loop = f.boolean_or("loop", false);
    } else if (type == "square") {
      corners = square_points(f.vector3("centre_m"), f.number("side_m", 1e-3, 1e3));
      loop = f.boolean_or("loop", true);
    } else {
      corners = lawnmower_points(f.vector3("centre_m"), f.number("width_m", 1e-3, 1e3),
                                 f.number("length_m", 1e-3, 1e3),
                                 static_cast<int>(f.integer("lanes", 2, 1000)));
      loop = f.boolean_or("loop", false);
    }
    const double speed = f.number("speed_mps", 1e-3, 100.0);
    motion = make_polyline(std::move(corners), speed, loop, f.number_or("start_s", 0.0, 0.0, 1e5),
                           options);
  } else if (type == "circle" || type == "figure8") {
    const Eigen::Vector3d centre = f.vector3("centre_m");
    const double size =
        type == "circle" ? f.number("radius_m", 1e-3, 1e3) : f.number("size_m", 1e-3, 1e3);
    const double period = f.number("period_s", -1e5, 1e5);
    if (std::abs(period) < 1e-3) throw f.error("period_s", "must not be 0");
    const double phase = f.number_or("phase_deg", 0.0, -3600.0, 3600.0) * kDeg;
    motion = type == "circle" ? make_circle(centre, size, period, phase, options)
                              : make_figure8(centre, size, period, phase, options);
  } else {
    const std::filesystem::path file = folder / f.text("file");
    Trajectory trajectory = io::read_tum(file);
    const std::string frame = f.choice_or("frame", "world", {"world", "camera"});
    if (frame == "camera") {
      std::vector<StampedPose> world;
      for (const StampedPose& pose : trajectory.samples())
        world.push_back({pose.t_s, world_from_camera * pose.pose});
      trajectory = Trajectory(std::move(world));
    }
    if (trajectory.empty()) throw f.error("file", "the file holds no poses");
    motion = make_sampled(std::move(trajectory), f.number_or("offset_s", 0.0, -1e9, 1e9));
  }
  if (f.has("flips")) {
    YamlFields flips = f.map("flips");
    FlipOptions o;
    o.first_s = flips.number_or("first_s", o.first_s, 0.0, 1e5);
    o.interval_s = flips.number_or("interval_s", o.interval_s, 1e-3, 1e5);
    o.count = static_cast<int>(flips.integer_or("count", o.count, 0, 100000));
    o.duration_s = flips.number_or("duration_s", o.duration_s, 0.05, 60.0);
    o.axis = flips.vector3_or("axis", o.axis);
    if (o.axis.norm() < 1e-9) throw flips.error("axis", "must not be zero");
    o.drop_m = flips.number_or("drop_m", o.drop_m, 0.0, 10.0);
    if (o.count > 1 && o.interval_s < o.duration_s)
      throw flips.error("interval_s", "flips would overlap: interval_s < duration_s");
    flips.finish();
    motion = make_flips(std::move(motion), o);
  }
  f.finish();
  return motion;
}

}  // namespace

LedConfig read_led(YamlFields f) {
  LedConfig led;
  led.id = static_cast<int>(f.integer("id", 0, std::numeric_limits<int>::max()));
  led.position_m = f.vector3("position_m");
  led.direction = f.vector3_or("direction", led.direction);
  if (led.direction.norm() < 1e-9) throw f.error("direction", "must not be zero");
  led.frequency_hz = f.number("frequency_hz", 1e-3, 1e5);
  led.duty_cycle = f.number_or("duty_cycle", led.duty_cycle, 1e-3, 0.999);
  led.phase = f.number_or("phase", led.phase, -1e6, 1e6);
  if (f.has("code")) {
    const std::string code = f.text("code");
    for (const char c : code) {
      if (c != '0' && c != '1') throw f.error("code", "a blink code is a string of 0 and 1");
      led.code.push_back(c == '1');
    }
    if (led.code.empty()) throw f.error("code", "must not be empty");
  }
  led.intensity_lux = f.number_or("intensity_lux", led.intensity_lux, 0.0, 1e9);
  led.half_angle_deg = f.number_or("half_angle_deg", led.half_angle_deg, 0.1, 180.0);
  led.falloff = f.number_or("falloff", led.falloff, 0.0, 100.0);
  led.spot_sigma_px = f.number_or("spot_sigma_px", led.spot_sigma_px, 0.2, 20.0);
  f.finish();
  return led;
}

void read_frame(YamlFields f, FrameConfig& c) {
  c.rotors = static_cast<int>(f.integer_or("rotors", c.rotors, 4, 8));
  c.arm_length_m = f.number_or("arm_length_m", c.arm_length_m, 1e-3, 5.0);
  c.arm_width_m = f.number_or("arm_width_m", c.arm_width_m, 1e-4, 1.0);
  c.hub_radius_m = f.number_or("hub_radius_m", c.hub_radius_m, 0.0, 2.0);
  c.propeller_radius_m = f.number_or("propeller_radius_m", c.propeller_radius_m, 0.0, 3.0);
  c.propeller_height_m = f.number_or("propeller_height_m", c.propeller_height_m, -1.0, 1.0);
  c.blades = static_cast<int>(f.integer_or("blades", c.blades, 1, 8));
  c.blade_width = f.number_or("blade_width", c.blade_width, 1e-3, 0.99);
  c.rotor_hz = f.number_or("rotor_hz", c.rotor_hz, -2000.0, 2000.0);
  c.frame_albedo = f.number_or("frame_albedo", c.frame_albedo, 0.0, 1.0);
  c.blade_albedo = f.number_or("blade_albedo", c.blade_albedo, 0.0, 1.0);
  f.finish();
}

SensorConfig read_sensor(YamlFields sensor, std::uint64_t seed, const std::filesystem::path& folder,
                         std::string& output_format) {
  SensorConfig sensor_config;
  const SensorPreset preset = [&] {
    try {
      return sensor_preset(sensor.text_or("preset", "dvs128"));
    } catch (const ConfigError& e) {
      throw sensor.error("preset", e.detail());
    }
  }();
  sensor_config.preset = preset.name;
  sensor_config.camera = preset.camera;
  sensor_config.pixel = preset.pixel;
  sensor_config.noise = preset.noise;
  sensor_config.readout = preset.readout;
  output_format = preset.output_format;
  if (sensor.has("camera")) read_camera(sensor.map("camera"), sensor_config.camera);
  {
    YamlFields pose = sensor.map("pose");
    const Eigen::Vector3d position = pose.vector3("position_m");
    const Eigen::Vector3d target = pose.vector3("look_at_m");
    if ((target - position).norm() < 1e-9)
      throw pose.error("look_at_m", "must differ from position_m");
    const Eigen::Vector3d forward = (target - position).normalized();
    const Eigen::Vector3d fallback =
        std::abs(forward.z()) > 0.99 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
    sensor_config.world_from_camera = look_at(position, target, pose.vector3_or("up", fallback));
    pose.finish();
  }
  if (sensor.has("motion")) {
    YamlFields m = sensor.map("motion");
    sensor_config.motion.amplitude_deg = m.number_or("amplitude_deg", 0.0, 0.0, 45.0);
    sensor_config.motion.amplitude_m = m.number_or("amplitude_m", 0.0, 0.0, 1.0);
    sensor_config.motion.frequency_hz = m.number("frequency_hz", 0.0, 1000.0);
    m.finish();
  }
  if (sensor.has("carrier"))
    sensor_config.carrier =
        read_motion(sensor.map("carrier"), seed * 7919ULL, folder, RigidTransform());
  if (sensor.has("pixel")) read_pixel(sensor.map("pixel"), sensor_config.pixel);
  if (sensor.has("noise")) read_noise(sensor.map("noise"), sensor_config.noise);
  if (sensor.has("readout")) {
    YamlFields r = sensor.map("readout");
    sensor_config.readout.max_rate_eps =
        r.number_or("max_rate_eps", sensor_config.readout.max_rate_eps, 1.0, 1e12);
    sensor_config.readout.max_delay_us =
        r.number_or("max_delay_us", sensor_config.readout.max_delay_us, 0.0, 1e9);
    r.finish();
  }
  sensor.finish();
  return sensor_config;
}

RigidTransform look_at(const Eigen::Vector3d& position_m, const Eigen::Vector3d& target_m,
                       const Eigen::Vector3d& up) {
  const Eigen::Vector3d forward = (target_m - position_m).normalized();
  Eigen::Vector3d right = forward.cross(up);
  if (right.norm() < 1e-6) right = forward.cross(Eigen::Vector3d::UnitY());
  if (right.norm() < 1e-6) right = forward.cross(Eigen::Vector3d::UnitX());
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d rotation;
  rotation.col(0) = right;
  rotation.col(1) = down;
  rotation.col(2) = forward;
  return RigidTransform(rotation, position_m);
}

Scenario parse_scenario(const std::string& text, const std::string& file,
                        const std::filesystem::path& folder) {
  YamlFields top(io::parse_yaml(text, file), "", file);
  Scenario s;
  s.name = top.text_or("name", s.name);
  s.description = top.text_or("description", "");
  s.seed = static_cast<std::uint64_t>(
      top.integer_or("seed", 1, 0, std::numeric_limits<long long>::max()));
  s.duration_s = top.number("duration_s", 1e-3, 3600.0);
  s.start_time_s = top.number_or("start_time_s", 0.0, 0.0, 1e9);
  s.render_rate_hz = top.number_or("render_rate_hz", s.render_rate_hz, 10.0, 100000.0);
  s.output_format = top.text_or("output_format", "");

  std::string sensor_format;
  s.sensor = read_sensor(top.map("sensor"), s.seed, folder, sensor_format);
  if (s.output_format.empty()) s.output_format = sensor_format;

  if (top.has("lighting")) {
    YamlFields l = top.map("lighting");
    LightingConfig& c = s.lighting;
    c.ambient_lux = l.number_or("ambient_lux", c.ambient_lux, 0.0, 1e6);
    c.flicker_hz = l.number_or("flicker_hz", c.flicker_hz, 0.0, 10000.0);
    c.flicker_depth = l.number_or("flicker_depth", c.flicker_hz > 0 ? 0.3 : 0.0, 0.0, 1.0);
    c.strobe_rate_hz = l.number_or("strobe_rate_hz", c.strobe_rate_hz, 0.0, 10000.0);
    c.strobe_duration_us = l.number_or("strobe_duration_us", c.strobe_duration_us, 1.0, 1e6);
    c.strobe_lux = l.number_or("strobe_lux", c.strobe_lux, 0.0, 1e9);
    l.finish();
  }
  if (top.has("background")) {
    YamlFields b = top.map("background");
    BackgroundConfig& c = s.background;
    c.enabled = b.boolean_or("enabled", true);
    c.plane_z_m = b.number_or("plane_z_m", c.plane_z_m, -1e4, 1e4);
    c.texture = b.choice_or("texture", c.texture, {"noise", "checker", "blobs", "uniform"});
    c.albedo = b.number_or("albedo", c.albedo, 0.0, 1.0);
    c.contrast = b.number_or("contrast", c.contrast, 0.0, 1.0);
    c.tile_m = b.number_or("tile_m", c.tile_m, 1e-4, 1e3);
    b.finish();
  }
  if (top.has("ground_truth")) {
    YamlFields g = top.map("ground_truth");
    GroundTruthConfig& c = s.ground_truth;
    c.pose_rate_hz = g.number_or("pose_rate_hz", c.pose_rate_hz, 1.0, 1e5);
    c.led_rate_hz = g.number_or("led_rate_hz", c.led_rate_hz, 1.0, 1e5);
    c.box_rate_hz = g.number_or("box_rate_hz", c.box_rate_hz, 0.0, 1e5);
    g.finish();
  }
  std::uint64_t body_seed = s.seed * 1000003ULL;
  for (YamlFields& b : top.maps("bodies")) {
    BodyConfig body;
    body.name = b.text("name");
    if (b.has("frame")) {
      const YAML::Node frame = b.node("frame");
      if (frame.IsScalar() && frame.Scalar() == "none") {
        body.has_frame = false;
      } else {
        read_frame(YamlFields(frame, b.path_of("frame"), file), body.frame);
      }
    }
    if (b.has("leds"))
      for (YamlFields& led : b.maps("leds")) body.leds.push_back(read_led(led));
    body.motion = read_motion(b.map("motion"), ++body_seed, folder, s.sensor.world_from_camera);
    b.finish();
    s.bodies.push_back(std::move(body));
  }
  top.finish();
  try {
    const CameraModel check(s.sensor.camera);
  } catch (const ConfigError& e) {
    throw ConfigError("sensor.camera." + e.key(), e.detail(), file);
  }
  try {
    validate(s);
  } catch (const ConfigError& e) {
    throw ConfigError(e.key(), e.detail(), file);
  }
  return s;
}

Scenario load_scenario(const std::filesystem::path& path) {
  return parse_scenario(io::read_text_file(path), path.string(), path.parent_path());
}

}  // namespace evmocap::sim
