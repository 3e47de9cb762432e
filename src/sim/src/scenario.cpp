#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/sim/scenario.hpp>
#include <set>

namespace evmocap::sim {
namespace {

CameraModel::Config pinhole(std::uint32_t width, std::uint32_t height, double f_px,
                            std::vector<double> plumb_bob) {
  CameraModel::Config camera;
  camera.width_px = width;
  camera.height_px = height;
  camera.fx_px = f_px;
  camera.fy_px = f_px;
  camera.cx_px = (width - 1) / 2.0;
  camera.cy_px = (height - 1) / 2.0;
  camera.distortion = DistortionModel::kPlumbBob;
  camera.coefficients = std::move(plumb_bob);
  return camera;
}

void require(bool ok, const std::string& key, const std::string& detail) {
  if (!ok) throw ConfigError(key, detail);
}

}  // namespace

std::vector<std::string> sensor_preset_names() {
  return {"dvs128", "davis346", "prophesee-gen3-vga", "imx636"};
}

SensorPreset sensor_preset(const std::string& name) {
  SensorPreset preset;
  preset.name = name;
  if (name == "dvs128") {
    // 40 um pixels behind a 4.5 mm lens; slow USB read-out, the jAER file format.
    preset.camera = pinhole(128, 128, 112.5, {-0.08, 0.01, 0.0, 0.0, 0.0});
    preset.pixel.threshold_on = 0.2;
    preset.pixel.threshold_off = 0.2;
    preset.pixel.threshold_sigma = 0.03;
    preset.pixel.refractory_us = 100.0;
    preset.pixel.cutoff_max_hz = 6000.0;
    preset.pixel.latency_us = 15.0;
    preset.pixel.latency_jitter_us = 3.0;
    preset.noise.leak_hz = 0.05;
    preset.noise.shot_hz = 0.1;
    preset.readout = {1e6, 5000.0};
    preset.output_format = "aedat2";
  } else if (name == "davis346") {
    // 18.5 um pixels, 4.5 mm lens.
    preset.camera = pinhole(346, 260, 243.0, {-0.12, 0.02, 0.0, 0.0, 0.0});
    preset.pixel.refractory_us = 30.0;
    preset.pixel.cutoff_max_hz = 8000.0;
    preset.readout = {12e6, 2000.0};
    preset.output_format = "aedat4";
  } else if (name == "prophesee-gen3-vga") {
    // 15 um pixels, 8 mm lens: a 183 cm arena fills the view from 2.8 m.
    preset.camera = pinhole(640, 480, 533.3, {-0.05, 0.01, 0.0, 0.0, 0.0});
    preset.pixel.threshold_on = 0.22;
    preset.pixel.threshold_off = 0.28;
    preset.pixel.refractory_us = 20.0;
    preset.pixel.cutoff_max_hz = 10000.0;
    preset.pixel.latency_us = 40.0;
    preset.pixel.latency_jitter_us = 8.0;
    preset.readout = {66e6, 1000.0};
    preset.output_format = "evt3";
  } else if (name == "imx636") {
    // 4.86 um pixels, 4 mm lens.
    preset.camera = pinhole(1280, 720, 823.0, {-0.06, 0.01, 0.0, 0.0, 0.0});
    preset.pixel.threshold_on = 0.2;
    preset.pixel.threshold_off = 0.25;
    preset.pixel.refractory_us = 10.0;
    preset.pixel.cutoff_max_hz = 12000.0;
    preset.pixel.latency_us = 30.0;
    preset.pixel.latency_jitter_us = 6.0;
    preset.readout = {1e9, 500.0};
    preset.output_format = "evt3";
  } else {
    std::string names;
    for (const std::string& known : sensor_preset_names())
      names += (names.empty() ? "" : ", ") + known;
    throw ConfigError("sensor.preset", "unknown preset '" + name + "' (known: " + names + ")");
  }
  return preset;
}

void validate(const Scenario& s) {
  require(s.duration_s > 0.0 && s.duration_s <= 3600.0, "duration_s", "must be in (0, 3600]");
  require(std::isfinite(s.start_time_s) && s.start_time_s >= 0.0, "start_time_s", "must be >= 0");
  require(s.render_rate_hz >= 10.0 && s.render_rate_hz <= 100000.0, "render_rate_hz",
          "must be in [10, 100000]");
  const PixelConfig& p = s.sensor.pixel;
  require(p.threshold_on > 0.0, "sensor.pixel.threshold_on", "must be > 0");
  require(p.threshold_off > 0.0, "sensor.pixel.threshold_off", "must be > 0");
  require(p.threshold_sigma >= 0.0, "sensor.pixel.threshold_sigma", "must be >= 0");
  require(p.refractory_us >= 0.0, "sensor.pixel.refractory_us", "must be >= 0");
  require(p.cutoff_max_hz > 0.0, "sensor.pixel.cutoff_max_hz", "must be > 0");
  require(p.cutoff_half_lux > 0.0, "sensor.pixel.cutoff_half_lux", "must be > 0");
  require(p.dark_lux > 0.0, "sensor.pixel.dark_lux", "must be > 0");
  require(p.latency_us >= 0.0, "sensor.pixel.latency_us", "must be >= 0");
  require(p.latency_jitter_us >= 0.0, "sensor.pixel.latency_jitter_us", "must be >= 0");
  const NoiseConfig& n = s.sensor.noise;
  require(n.leak_hz >= 0.0, "sensor.noise.leak_hz", "must be >= 0");
  require(n.shot_hz >= 0.0, "sensor.noise.shot_hz", "must be >= 0");
  require(n.shot_reference_lux > 0.0, "sensor.noise.shot_reference_lux", "must be > 0");
  require(n.hot_pixels >= 0, "sensor.noise.hot_pixels", "must be >= 0");
  require(n.hot_pixel_hz >= 0.0, "sensor.noise.hot_pixel_hz", "must be >= 0");
  require(s.sensor.readout.max_rate_eps > 0.0, "sensor.readout.max_rate_eps", "must be > 0");
  require(s.sensor.readout.max_delay_us >= 0.0, "sensor.readout.max_delay_us", "must be >= 0");
  const std::size_t pixels =
      static_cast<std::size_t>(s.sensor.camera.width_px) * s.sensor.camera.height_px;
  require(s.sensor.camera.width_px <= 4096 && s.sensor.camera.height_px <= 4096, "sensor.camera",
          "at most 4096 x 4096 pixels");
  require(static_cast<std::size_t>(n.hot_pixels) <= pixels, "sensor.noise.hot_pixels",
          "more hot pixels than pixels");
  const LightingConfig& l = s.lighting;
  require(l.ambient_lux >= 0.0 && l.ambient_lux <= 1e6, "lighting.ambient_lux",
          "must be in [0, 1e6]");
  require(l.flicker_hz >= 0.0, "lighting.flicker_hz", "must be >= 0");
  require(l.flicker_depth >= 0.0 && l.flicker_depth <= 1.0, "lighting.flicker_depth",
          "must be in [0, 1]");
  require(l.strobe_rate_hz >= 0.0 && l.strobe_rate_hz <= 10000.0, "lighting.strobe_rate_hz",
          "must be in [0, 10000]");
  require(l.strobe_rate_hz == 0.0 || l.strobe_duration_us * 1e-6 * l.strobe_rate_hz < 1.0,
          "lighting.strobe_duration_us", "the strobe would never switch off");
  require(l.strobe_lux >= 0.0, "lighting.strobe_lux", "must be >= 0");
  const BackgroundConfig& b = s.background;
  require(b.texture == "noise" || b.texture == "checker" || b.texture == "blobs" ||
              b.texture == "uniform",
          "background.texture", "must be noise, checker, blobs or uniform");
  require(b.albedo >= 0.0 && b.albedo <= 1.0, "background.albedo", "must be in [0, 1]");
  require(b.contrast >= 0.0 && b.contrast <= 1.0, "background.contrast", "must be in [0, 1]");
  require(b.tile_m > 0.0, "background.tile_m", "must be > 0");
  require(s.ground_truth.pose_rate_hz > 0.0, "ground_truth.pose_rate_hz", "must be > 0");
  require(s.ground_truth.led_rate_hz > 0.0, "ground_truth.led_rate_hz", "must be > 0");
  require(s.ground_truth.box_rate_hz >= 0.0, "ground_truth.box_rate_hz", "must be >= 0");
  require(s.bodies.size() <= 256, "bodies", "at most 256 bodies");
  std::set<std::string> names;
  for (std::size_t i = 0; i < s.bodies.size(); ++i) {
    const BodyConfig& body = s.bodies[i];
    const std::string key = "bodies[" + std::to_string(i) + "]";
    require(!body.name.empty(), key + ".name", "must not be empty");
    require(names.insert(body.name).second, key + ".name", "'" + body.name + "' is used twice");
    require(body.motion != nullptr, key + ".motion", "missing");
    const FrameConfig& f = body.frame;
    require(f.rotors == 4 || f.rotors == 6 || f.rotors == 8, key + ".frame.rotors",
            "must be 4, 6 or 8");
    require(f.arm_length_m > 0.0 && f.arm_length_m < 5.0, key + ".frame.arm_length_m",
            "must be in (0, 5)");
    require(f.arm_width_m > 0.0 && f.arm_width_m < f.arm_length_m, key + ".frame.arm_width_m",
            "must be in (0, arm_length_m)");
    require(f.hub_radius_m >= 0.0 && f.hub_radius_m < f.arm_length_m, key + ".frame.hub_radius_m",
            "must be in [0, arm_length_m)");
    require(f.propeller_radius_m >= 0.0 && f.propeller_radius_m < f.arm_length_m * 1.5,
            key + ".frame.propeller_radius_m", "must be in [0, 1.5 arm_length_m)");
    require(f.blades >= 1 && f.blades <= 8, key + ".frame.blades", "must be in [1, 8]");
    require(f.blade_width > 0.0 && f.blade_width * f.blades < 1.0, key + ".frame.blade_width",
            "must be > 0 with blades x blade_width < 1");
    require(std::abs(f.rotor_hz) <= 2000.0, key + ".frame.rotor_hz", "must be in [-2000, 2000]");
    require(f.frame_albedo >= 0.0 && f.frame_albedo <= 1.0, key + ".frame.frame_albedo",
            "must be in [0, 1]");
    require(f.blade_albedo >= 0.0 && f.blade_albedo <= 1.0, key + ".frame.blade_albedo",
            "must be in [0, 1]");
    std::set<int> ids;
    for (std::size_t j = 0; j < body.leds.size(); ++j) {
      const LedConfig& led = body.leds[j];
      const std::string led_key = key + ".leds[" + std::to_string(j) + "]";
      require(ids.insert(led.id).second, led_key + ".id",
              "LED id " + std::to_string(led.id) + " is used twice");
      require(led.frequency_hz > 0.0 && led.frequency_hz <= 100000.0, led_key + ".frequency_hz",
              "must be in (0, 100000]");
      require(led.duty_cycle > 0.0 && led.duty_cycle < 1.0, led_key + ".duty_cycle",
              "must be in (0, 1)");
      require(std::isfinite(led.phase), led_key + ".phase", "must be finite");
      require(led.intensity_lux >= 0.0, led_key + ".intensity_lux", "must be >= 0");
      require(led.half_angle_deg > 0.0 && led.half_angle_deg <= 180.0, led_key + ".half_angle_deg",
              "must be in (0, 180]");
      require(led.falloff >= 0.0, led_key + ".falloff", "must be >= 0");
      require(led.spot_sigma_px >= 0.2 && led.spot_sigma_px <= 20.0, led_key + ".spot_sigma_px",
              "must be in [0.2, 20]");
      require(led.direction.norm() > 1e-9, led_key + ".direction", "must not be zero");
    }
  }
}

}  // namespace evmocap::sim
