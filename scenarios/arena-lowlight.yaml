# The paper's setup: a Prophesee Gen3 VGA camera on the ceiling, 2.8 m above an arena of
# 183 x 183 cm covered in white foam mats; 3 Tello-class drones
# at 0.5 m and up in 25 cm steps (the paper flies them at 80 cm; distinct heights keep
# their crossing paths apart) flying its Figure 4 patterns (square, circle, lawnmower, cubic spline).
# The paper's weak-light condition: 23 lux. The photoreceptors slow down and shot noise rises.
# Each carries four LEDs on top of its motors, facing up, at its own four frequencies (700 Hz
# and up in 100 Hz steps).
name: arena-lowlight
description: arena-3 at the paper's weak light, 23 lux
seed: 3
duration_s: 10.0
render_rate_hz: 1000

sensor:
  preset: prophesee-gen3-vga
  pose:
    position_m: [0.0, 0.0, 2.8]
    look_at_m: [0.0, 0.0, 0.0]
    up: [0.0, 1.0, 0.0]

lighting:
  ambient_lux: 23

background:            # foam mats, 61 cm tiles
  plane_z_m: 0.0
  texture: checker
  albedo: 0.8
  contrast: 0.05
  tile_m: 0.61

ground_truth:
  box_rate_hz: 50

bodies:
  - name: tello1
    frame:                    # a Tello-class quadrotor
      arm_length_m: 0.05
      arm_width_m: 0.012
      hub_radius_m: 0.035
      propeller_radius_m: 0.038
      propeller_height_m: 0.012
      blades: 2
      rotor_hz: 250
      frame_albedo: 0.3
      blade_albedo: 0.35
    leds:
      - {id: 0, position_m: [0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 700, intensity_lux: 60000, half_angle_deg: 50}
      - {id: 1, position_m: [-0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 800, intensity_lux: 60000, half_angle_deg: 50}
      - {id: 2, position_m: [-0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 900, intensity_lux: 60000, half_angle_deg: 50}
      - {id: 3, position_m: [0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 1000, intensity_lux: 60000, half_angle_deg: 50}
    motion:
      type: square
      centre_m: [0.0, 0.0, 0.50]
      side_m: 1.2
      speed_mps: 0.5
      yaw_deg: 0
  - name: tello2
    frame:                    # a Tello-class quadrotor
      arm_length_m: 0.05
      arm_width_m: 0.012
      hub_radius_m: 0.035
      propeller_radius_m: 0.038
      propeller_height_m: 0.012
      blades: 2
      rotor_hz: 250
      frame_albedo: 0.3
      blade_albedo: 0.35
    leds:
      - {id: 0, position_m: [0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 1100, intensity_lux: 60000, half_angle_deg: 50}
      - {id: 1, position_m: [-0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 1200, intensity_lux: 60000, half_angle_deg: 50}
      - {id: 2, position_m: [-0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 1300, intensity_lux: 60000, half_angle_deg: 50}
      - {id: 3, position_m: [0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 1400, intensity_lux: 60000, half_angle_deg: 50}
    motion:
      type: circle
      centre_m: [0.0, 0.0, 0.75]
      radius_m: 0.45
      period_s: 6.0
  - name: tello3
    frame:                    # a Tello-class quadrotor
      arm_length_m: 0.05
      arm_width_m: 0.012
      hub_radius_m: 0.035
      propeller_radius_m: 0.038
      propeller_height_m: 0.012
      blades: 2
      rotor_hz: 250
      frame_albedo: 0.3
      blade_albedo: 0.35
    leds:
      - {id: 0, position_m: [0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 1500, intensity_lux: 60000, half_angle_deg: 50}
      - {id: 1, position_m: [-0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 1600, intensity_lux: 60000, half_angle_deg: 50}
      - {id: 2, position_m: [-0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 1700, intensity_lux: 60000, half_angle_deg: 50}
      - {id: 3, position_m: [0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 1800, intensity_lux: 60000, half_angle_deg: 50}
    motion:
      type: lawnmower
      centre_m: [0.0, 0.0, 1.00]
      width_m: 1.2
      length_m: 1.2
      lanes: 4
      speed_mps: 0.6
      loop: true
