# arena-3-markerless with the camera mount shaking (0.4 degrees at 2.5 Hz).
# The paper's setup: a Prophesee Gen3 VGA camera on the ceiling, 2.8 m above an arena of
# 183 x 183 cm covered in white foam mats; 3 Tello-class drones
# at 0.5 m and up in 25 cm steps (the paper flies them at 80 cm; distinct heights keep
# their crossing paths apart) flying its Figure 4 patterns (square, circle, lawnmower, cubic spline).
name: arena-3-markerless-shaky
description: arena-3-markerless with the camera mount shaking
seed: 3
duration_s: 10.0
render_rate_hz: 1000

sensor:
  preset: prophesee-gen3-vga
  pose:
    position_m: [0.0, 0.0, 2.8]
    look_at_m: [0.0, 0.0, 0.0]
    up: [0.0, 1.0, 0.0]
  motion:              # the camera mount shakes: the whole floor produces events
    amplitude_deg: 0.4
    amplitude_m: 0.002
    frequency_hz: 2.5

lighting:
  ambient_lux: 652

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
    motion:                   # a 1.2 m square from the corner opposite tello3's start
      type: polyline
      points_m: [[0.6, 0.6, 0.50], [-0.6, 0.6, 0.50], [-0.6, -0.6, 0.50], [0.6, -0.6, 0.50]]
      loop: true
      speed_mps: 0.5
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
    motion:
      type: lawnmower
      centre_m: [0.0, 0.0, 1.00]
      width_m: 1.2
      length_m: 1.2
      lanes: 4
      speed_mps: 0.6
      loop: true
