#pragma once

/// @file
/// @brief Everything a simulation is made of: the sensor and its pixel model, the lighting, the
/// background, and the bodies with their LEDs, frames, propellers and motions. Plain data; a
/// Scenario is built from YAML by load_scenario() or by hand.

#include <cstdint>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/rigid_transform.hpp>
#include <evmocap/sim/motion.hpp>
#include <memory>
#include <string>
#include <vector>

namespace evmocap::sim {

/// @brief The DVS pixel: log-intensity change detection behind a photoreceptor low-pass.
struct PixelConfig {
  double threshold_on{0.25};     ///< ON contrast threshold, log units
  double threshold_off{0.25};    ///< OFF contrast threshold, log units
  double threshold_sigma{0.03};  ///< per-pixel threshold mismatch, standard deviation, log units
  double refractory_us{100.0};   ///< minimum time between two events of a pixel
  /// Photoreceptor bandwidth: cutoff = cutoff_max_hz * I / (I + cutoff_half_lux), so a bright
  /// LED is followed at kHz while a dim background is low-passed.
  double cutoff_max_hz{8000.0};
  double cutoff_half_lux{300.0};
  double dark_lux{0.5};           ///< dark current, as illuminance: the floor of the log
  double latency_us{40.0};        ///< mean delay from a crossing to its timestamp
  double latency_jitter_us{5.0};  ///< standard deviation of that delay
};

/// @brief Events that no change of light caused.
struct NoiseConfig {
  double leak_hz{0.1};             ///< leak (background activity) ON events per pixel per second
  double leak_sigma{0.5};          ///< per-pixel spread of the leak rate (log-normal sigma)
  double shot_hz{0.1};             ///< shot-noise events per pixel per second at shot_reference_lux
  double shot_reference_lux{100};  ///< shot noise scales with reference / illuminance (capped 20x)
  int hot_pixels{0};               ///< pixels that fire on their own
  double hot_pixel_hz{300.0};      ///< rate of each hot pixel
};

/// @brief The sensor's read-out: events leave at most at max_rate_eps; an event that would wait
/// longer than max_delay_us is dropped (and counted).
struct ReadoutConfig {
  double max_rate_eps{50e6};
  double max_delay_us{1000.0};
};

/// @brief Camera shake: the mount rotates and translates sinusoidally.
struct CameraMotionConfig {
  double amplitude_deg{0.0};  ///< rotation amplitude about each axis
  double amplitude_m{0.0};    ///< translation amplitude along each axis
  double frequency_hz{0.0};   ///< dominant frequency (three incommensurate ones around it)
};

/// @brief The sensor: camera model, where it is, and its pixel, noise and read-out models.
struct SensorConfig {
  std::string preset{"dvs128"};
  CameraModel::Config camera{};
  RigidTransform world_from_camera{};  ///< camera pose (z forward, y down), on its carrier if any
  CameraMotionConfig motion{};
  /// The camera rides on a moving carrier (a drone): its pose is carrier(t) * world_from_camera.
  std::shared_ptr<const Motion> carrier{};
  PixelConfig pixel{};
  NoiseConfig noise{};
  ReadoutConfig readout{};
};

/// @brief Light falling on the scene.
struct LightingConfig {
  double ambient_lux{652.0};         ///< illuminance of the scene (the paper: 652 or 23 lux)
  double flicker_hz{0.0};            ///< mains flicker of the room lights (100 or 120 Hz); 0: none
  double flicker_depth{0.0};         ///< relative modulation of the ambient light, 0..1
  double strobe_rate_hz{0.0};        ///< infrared strobe of a mocap rig; 0: none
  double strobe_duration_us{300.0};  ///< length of each strobe burst
  double strobe_lux{20000.0};        ///< extra illuminance during a burst
};

/// @brief A textured plane behind the bodies (a floor or a ceiling).
struct BackgroundConfig {
  bool enabled{true};
  double plane_z_m{0.0};         ///< the plane z = plane_z_m of the world frame
  std::string texture{"noise"};  ///< noise | checker | blobs (hard-edged patches) | uniform
  double albedo{0.5};            ///< mean reflectance
  double contrast{0.3};          ///< relative reflectance variation of the texture
  double tile_m{0.1};            ///< texture scale
};

/// @brief An LED on a body.
struct LedConfig {
  int id{0};
  Eigen::Vector3d position_m{Eigen::Vector3d::Zero()};  ///< body frame
  Eigen::Vector3d direction{0.0, 0.0, -1.0};            ///< emission axis, body frame
  double frequency_hz{1000.0};
  double duty_cycle{0.5};         ///< fraction of each period the LED is on
  double phase{0.0};              ///< fraction of a period by which the LED is late
  std::vector<bool> code{};       ///< a blink code (bits, one per period) instead of a square wave
  double intensity_lux{40000.0};  ///< illuminance on one pixel from 1 m, on the axis
  double half_angle_deg{60.0};    ///< emission cone; the LED is invisible beyond it
  double falloff{1.0};            ///< intensity ~ cos(angle)^falloff inside the cone
  double spot_sigma_px{0.7};      ///< optical blur of the LED's image
};

/// @brief The silhouette of a multirotor in its body frame (z up; a quadrotor in X
/// configuration, a hexa- or octocopter with its arms spread evenly the same way).
struct FrameConfig {
  int rotors{4};             ///< 4, 6 or 8 arms, the first at 180 / rotors degrees from x
  double arm_length_m{0.1};  ///< centre to rotor axis
  double arm_width_m{0.015};
  double hub_radius_m{0.04};
  double propeller_radius_m{0.06};
  double propeller_height_m{0.015};  ///< propeller plane above the frame plane
  int blades{2};
  double blade_width{0.15};  ///< fraction of a turn each blade covers at its tip
  double rotor_hz{150.0};    ///< propeller revolutions per second
  double frame_albedo{0.08};
  double blade_albedo{0.2};
};

/// @brief One rigid body.
struct BodyConfig {
  std::string name;
  FrameConfig frame{};
  bool has_frame{true};
  std::vector<LedConfig> leds{};
  std::shared_ptr<const Motion> motion{};
};

/// @brief What ground truth to write, and how often.
struct GroundTruthConfig {
  double pose_rate_hz{1000.0};
  double led_rate_hz{1000.0};
  double box_rate_hz{50.0};
};

/// @brief A whole simulation.
struct Scenario {
  std::string name{"scenario"};
  std::string description{};
  std::uint64_t seed{1};
  double duration_s{1.0};
  double start_time_s{0.0};       ///< time of the first event (timestamps start here)
  double render_rate_hz{2000.0};  ///< scene samples per second (between them, per-pixel
                                  ///< light changes are integrated exactly)
  SensorConfig sensor{};
  LightingConfig lighting{};
  BackgroundConfig background{};
  std::vector<BodyConfig> bodies{};
  GroundTruthConfig ground_truth{};
  std::string output_format{};  ///< io format name; empty: what the sensor preset writes
};

/// @brief A sensor preset: camera, pixel parameters and the file format it writes.
struct SensorPreset {
  std::string name;
  CameraModel::Config camera;
  PixelConfig pixel;
  NoiseConfig noise;
  ReadoutConfig readout;
  std::string output_format;
};

/// @return the names of the presets: dvs128, davis346, prophesee-gen3-vga, imx636.
[[nodiscard]] std::vector<std::string> sensor_preset_names();
/// @throws ConfigError("sensor.preset") for an unknown name.
[[nodiscard]] SensorPreset sensor_preset(const std::string& name);

/// @brief Checks a scenario built by hand for impossible values.
/// @throws ConfigError naming the field.
void validate(const Scenario& scenario);

}  // namespace evmocap::sim
