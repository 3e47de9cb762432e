# Calibrating a camera with a board of nine blinking LEDs (3 x 3, 5 cm apart) waved 0.35 to
# 0.6 m before a DAVIS346: the board sweeps the field of view and tilts up to 35 degrees
# about both axes (its poses in calibration-board.tum, in the camera frame). `evmocap
# calibrate` on its events recovers the sensor's intrinsics and distortion.
name: calibration-board
description: DAVIS346, a 3 x 3 LED board waved before it for calibration
seed: 4
duration_s: 8.0
render_rate_hz: 2000
sensor:
  preset: davis346
  pose:
    position_m: [0.0, 0.0, 0.0]
    look_at_m: [0.0, 0.0, 1.0]
    up: [0.0, -1.0, 0.0]
lighting:
  ambient_lux: 300
background:
  plane_z_m: 3.0
  texture: noise
  albedo: 0.5
  contrast: 0.2
  tile_m: 0.25
bodies:
  - name: board
    frame:                 # no quadrotor: a thin rod that hardly shows
      arm_length_m: 0.001
      arm_width_m: 0.0001
      hub_radius_m: 0.0
      propeller_radius_m: 0.0
      rotor_hz: 0
      frame_albedo: 0.5
    leds:
      - {id: 0, position_m: [-0.05, -0.05, 0.0], frequency_hz: 600, half_angle_deg: 60, intensity_lux: 2000}
      - {id: 1, position_m: [-0.05, 0.00, 0.0], frequency_hz: 800, half_angle_deg: 60, intensity_lux: 2000}
      - {id: 2, position_m: [-0.05, 0.05, 0.0], frequency_hz: 1000, half_angle_deg: 60, intensity_lux: 2000}
      - {id: 3, position_m: [0.00, -0.05, 0.0], frequency_hz: 1200, half_angle_deg: 60, intensity_lux: 2000}
      - {id: 4, position_m: [0.00, 0.00, 0.0], frequency_hz: 1400, half_angle_deg: 60, intensity_lux: 2000}
      - {id: 5, position_m: [0.00, 0.05, 0.0], frequency_hz: 1600, half_angle_deg: 60, intensity_lux: 2000}
      - {id: 6, position_m: [0.05, -0.05, 0.0], frequency_hz: 1800, half_angle_deg: 60, intensity_lux: 2000}
      - {id: 7, position_m: [0.05, 0.00, 0.0], frequency_hz: 2000, half_angle_deg: 60, intensity_lux: 2000}
      - {id: 8, position_m: [0.05, 0.05, 0.0], frequency_hz: 2200, half_angle_deg: 60, intensity_lux: 2000}
    motion:
      type: tum
      file: calibration-board.tum
      frame: camera
