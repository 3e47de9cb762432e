#pragma once

/// @file
/// @brief A second generator, unlike the event simulator's kinematic paths: a quadrotor flown
/// by a position controller through rigid-body dynamics (thrust along a thrust axis mounted a
/// little off the LEDs' normal, rotor drag, gusts, a lagging attitude loop, flips), over a
/// DVS128 on the floor whose lens has strong barrel distortion and whose axis is off the
/// vertical, seen as rows of LED pixel positions every ~10 ms, as the thesis' tracker wrote
/// them. The geometry is the thesis' (four LEDs on a 20 cm square at 1 to 1.5 m). Its clean
/// rows, passed through apply_tracker_faults(), are what the pose stage is tested on.

#include <cstdint>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/marker_model.hpp>
#include <evmocap/core/trajectory.hpp>
#include <vector>

namespace evmocap::sim {

struct TrackerFlightConfig {
  double duration_s{60.0};      ///< flight time
  double row_period_s{0.01};    ///< the tracker writes a row this often
  double row_jitter_s{0.0008};  ///< +- uniform jitter of a row's time
  /// The true camera: a DVS128 with f about 90 px and strong barrel distortion.
  CameraModel::Config camera{128,
                             128,
                             90.0,
                             90.0,
                             65.2,
                             62.9,
                             0.0,
                             DistortionModel::kPlumbBob,
                             std::vector<double>{-0.32, 0.11, 0.001, -0.0005, 0.0}};
  double camera_tilt_deg{3.0};       ///< the camera's axis off the vertical
  double led_square_m{0.2};          ///< side of the LEDs' square (in the body's xy plane)
  double led_height_m{-0.02};        ///< the LEDs' z in the body frame (they face -z)
  double led_half_angle_deg{65.0};   ///< an LED is seen within this angle of its axis
  double thrust_axis_tilt_deg{2.0};  ///< the thrust axis off the body's z axis
  double min_height_m{1.0};          ///< waypoints' heights above the camera
  double max_height_m{1.5};
  double horizontal_range_m{0.4};         ///< waypoints within +- this of the camera's axis
  double drag_per_s{0.35};                ///< rotor drag, acceleration per m/s
  double gust_sigma_mps2{0.4};            ///< gusts, an Ornstein-Uhlenbeck acceleration
  double attitude_time_constant_s{0.06};  ///< how fast the attitude follows the controller
  double flip_interval_s{9.0};            ///< mean time between flips; 0: none
  double flip_duration_s{0.56};           ///< the thesis' mean
};

struct TrackerFlight {
  CameraModel camera;
  MarkerModel model;  ///< one body, "ardrone", LEDs 0..3 at 740/1030/1320/1610 Hz
  /// Clean rows: every LED in view and facing the camera, at its exact projection.
  std::vector<MarkerObservation> observations;
  Trajectory camera_from_body;                     ///< the truth at 1 kHz
  Eigen::Vector3d gravity_camera_mps2;             ///< gravity in the camera frame
  std::vector<std::pair<double, double>> flips_s;  ///< [start, end) of each flip
};

/// @brief Flies the quadrotor and writes the tracker's clean rows. Deterministic for a seed.
/// @throws ConfigError on a bad setting.
[[nodiscard]] TrackerFlight simulate_tracker_flight(const TrackerFlightConfig& config,
                                                    std::uint64_t seed);

}  // namespace evmocap::sim
